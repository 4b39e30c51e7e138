#include "eval/report.h"

#include <algorithm>
#include <map>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/fs.h"
#include "eval/sweep.h"

namespace fs = std::filesystem;

namespace hairlab {
namespace {

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string Base64(const std::string& bytes) {
  static const char* kTable = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const uint32_t b0 = static_cast<unsigned char>(bytes[i]);
    const uint32_t b1 = i + 1 < bytes.size() ? static_cast<unsigned char>(bytes[i + 1]) : 0;
    const uint32_t b2 = i + 2 < bytes.size() ? static_cast<unsigned char>(bytes[i + 2]) : 0;
    const uint32_t v = (b0 << 16) | (b1 << 8) | b2;
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? kTable[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kTable[v & 63] : '=';
  }
  return out;
}

std::string Number(const Json& v) {
  if (v.is_null()) return "<span class=null>null</span>";
  if (v.is_number_float()) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.4g", v.get<double>());
    return buf;
  }
  return Escape(v.is_string() ? v.get<std::string>() : v.dump());
}

const char* kStyle =
    "<style>body{font-family:sans-serif;margin:2em;max-width:1400px}table{border-collapse:collapse;"
    "margin:1em 0}td,th{border:1px solid #ccc;padding:2px 8px;text-align:right;font-size:90%}"
    "th{background:#eee}td:first-child{text-align:left}.null{color:#999}img{max-width:100%;"
    "border:1px solid #ddd;margin:4px 0}figure{display:inline-block;margin:0 1em 1em 0;"
    "max-width:45%;vertical-align:top}pre{background:#f6f6f6;padding:1em;overflow:auto;"
    "font-size:85%}</style>";

void FiguresOf(const fs::path& dir, const std::string& title, std::ostringstream& os) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  std::vector<fs::path> pngs;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".png") pngs.push_back(e.path());
  std::sort(pngs.begin(), pngs.end());
  if (pngs.empty()) return;
  os << "<h3>" << Escape(title) << "</h3>\n";
  for (const auto& p : pngs) {
    os << "<figure><img src=\"data:image/png;base64," << Base64(ReadFileBytes(p)) << "\"><figcaption>"
       << Escape(p.filename().string()) << "</figcaption></figure>\n";
  }
}

}  // namespace

void WriteReconstructionReport(const fs::path& recon_dir, const Json& evaluation, const fs::path& html) {
  std::ostringstream os;
  os << "<!doctype html><html><head><meta charset=utf-8><title>hairlab reconstruction</title>" << kStyle
     << "</head><body><h1>hairlab reconstruction</h1><p>" << Escape(fs::absolute(recon_dir).string()) << "</p>\n";
  if (!evaluation.is_null()) {
    const Json flat = FlattenJson(evaluation);
    os << "<h2>Metrics</h2><table><tr><th>metric</th><th>value</th><th>null model</th></tr>\n";
    for (auto it = flat.begin(); it != flat.end(); ++it) {
      if (it.key().rfind("null_model.", 0) == 0) continue;
      const std::string null_key = "null_model." + it.key().substr(it.key().find('.') + 1);
      os << "<tr><td>" << Escape(it.key()) << "</td><td>" << Number(it.value()) << "</td><td>";
      if (it.key().rfind("strands.", 0) == 0 && flat.contains(null_key)) os << Number(flat[null_key]);
      os << "</td></tr>\n";
    }
    os << "</table>\n";
  }
  std::error_code ec;
  if (fs::exists(recon_dir / "summary.json", ec)) {
    const Json summary = ReadJsonFile(recon_dir / "summary.json");
    os << "<h2>Timings and counts</h2><table><tr><th>key</th><th>value</th></tr>\n";
    const Json flat = FlattenJson(summary);
    for (auto it = flat.begin(); it != flat.end(); ++it)
      os << "<tr><td>" << Escape(it.key()) << "</td><td>" << Number(it.value()) << "</td></tr>\n";
    os << "</table>\n";
  }
  os << "<h2>Figures</h2>\n";
  FiguresOf(recon_dir / "figures", "whole model", os);
  if (fs::is_directory(recon_dir, ec)) {
    std::vector<fs::path> sensors;
    for (const auto& e : fs::directory_iterator(recon_dir))
      if (e.is_directory() && fs::is_directory(e.path() / "figures")) sensors.push_back(e.path());
    std::sort(sensors.begin(), sensors.end());
    for (const auto& s : sensors) FiguresOf(s / "figures", "sensor " + s.filename().string(), os);
  }
  if (fs::exists(recon_dir / "config.json", ec)) {
    os << "<h2>Config</h2><pre>" << Escape(ReadJsonFile(recon_dir / "config.json").dump(2)) << "</pre>\n";
  }
  os << "</body></html>\n";
  AtomicWriteFile(html, os.str());
}

void WriteSweepReport(const fs::path& sweep_dir, const fs::path& html) {
  const std::vector<Json> rows = ReadRows(sweep_dir / "rows.jsonl");
  if (rows.empty()) Fail(sweep_dir.string(), ": no rows to report");
  std::vector<std::string> option_keys, metric_keys;
  for (const auto& r : rows) {
    for (auto it = r["options"].begin(); it != r["options"].end(); ++it)
      if (std::find(option_keys.begin(), option_keys.end(), it.key()) == option_keys.end())
        option_keys.push_back(it.key());
    for (auto it = r.begin(); it != r.end(); ++it) {
      const std::string& k = it.key();
      if ((k.rfind("strands.", 0) == 0 || k.rfind("sensors.", 0) == 0 || k.rfind("alignment.", 0) == 0) &&
          it.value().is_number() && std::find(metric_keys.begin(), metric_keys.end(), k) == metric_keys.end())
        metric_keys.push_back(k);
    }
  }
  std::sort(metric_keys.begin(), metric_keys.end());
  std::ostringstream os;
  os << "<!doctype html><html><head><meta charset=utf-8><title>hairlab sweep</title>" << kStyle
     << "</head><body><h1>hairlab sweep</h1><p>" << Escape(fs::absolute(sweep_dir).string()) << ": " << rows.size()
     << " rows</p>\n<h2>Best point per metric</h2><table><tr><th>metric</th><th>best</th><th>options</th></tr>\n";
  for (const auto& k : metric_keys) {
    // Errors are better small, everything else large.
    const bool lower = k.find("error") != std::string::npos;
    const Json* best = nullptr;
    for (const auto& r : rows) {
      if (r.value("status", "") != "ok" || !r.contains(k) || !r[k].is_number()) continue;
      if (best == nullptr || (lower ? r[k].get<double>() < (*best)[k].get<double>()
                                    : r[k].get<double>() > (*best)[k].get<double>()))
        best = &r;
    }
    if (best == nullptr) continue;
    os << "<tr><td>" << Escape(k) << "</td><td>" << Number((*best)[k]) << "</td><td>"
       << Escape((*best)["options"].dump()) << " seed " << (*best)["seed"] << "</td></tr>\n";
  }
  os << "</table><h2>Rows</h2><table><tr><th>status</th><th>scene</th><th>seed</th>";
  for (const auto& k : option_keys) os << "<th>" << Escape(k) << "</th>";
  const std::vector<std::string> shown = {"strands.f1.2mm_20deg", "strands.f1.3mm_30deg",
                                          "strands.mean_error_mm.pred_to_true", "strands.strand_consistency"};
  for (const auto& k : shown) os << "<th>" << Escape(k) << "</th>";
  os << "</tr>\n";
  for (const auto& r : rows) {
    os << "<tr><td>" << Escape(r.value("status", "")) << "</td><td>" << Escape(r.value("scene", "")) << "</td><td>"
       << r["seed"] << "</td>";
    for (const auto& k : option_keys) os << "<td>" << (r["options"].contains(k) ? Number(r["options"][k]) : "") << "</td>";
    for (const auto& k : shown) os << "<td>" << (r.contains(k) ? Number(r[k]) : "") << "</td>";
    os << "</tr>\n";
  }
  os << "</table></body></html>\n";
  AtomicWriteFile(html, os.str());
}

}  // namespace hairlab
