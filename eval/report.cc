#include "eval/report.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <set>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "eval/html.h"
#include "eval/report_view3d.h"
#include "eval/study.h"
#include "eval/sweep.h"

namespace fs = std::filesystem;

namespace hairlab {
namespace {

std::string Number(const Json& v) {
  if (v.is_null()) return "<span class=null>null</span>";
  if (v.is_number_float()) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.4g", v.get<double>());
    return buf;
  }
  return HtmlEscape(v.is_string() ? v.get<std::string>() : v.dump());
}

const char* kStyle =
    "<style>body{font-family:sans-serif;margin:2em;max-width:1400px}table{border-collapse:collapse;"
    "margin:1em 0}td,th{border:1px solid #ccc;padding:2px 8px;text-align:right;font-size:90%}"
    "th{background:#eee}td:first-child{text-align:left}.null{color:#999}img{max-width:100%;"
    "border:1px solid #ddd;margin:4px 0}figure{display:inline-block;margin:0 1em 1em 0;"
    "max-width:45%;vertical-align:top}pre{background:#f6f6f6;padding:1em;overflow:auto;"
    "font-size:85%}.note{color:#444;font-size:90%}th[data-sort=up]::after{content:' \\25B2'}"
    "th[data-sort=down]::after{content:' \\25BC'}</style>";

// The figures' PNGs re-encoded as JPEG (the default scene's PNG figures
// alone made a 15.8 MB report); the caption names the PNG.
struct FigureBytes {
  int64_t png = 0, jpeg = 0, count = 0;
};

std::string JpegOf(const fs::path& png, int quality) {
  cv::Mat image = cv::imread(png.string(), cv::IMREAD_UNCHANGED);
  HAIRLAB_CHECK(!image.empty(), png.string(), ": cannot decode the figure (expected a PNG)");
  if (image.depth() == CV_16U) image.convertTo(image, CV_8U, 1.0 / 257.0);
  HAIRLAB_CHECK(image.depth() == CV_8U, png.string(), ": unexpected figure bit depth");
  if (image.channels() == 4) {  // composite on white: JPEG has no alpha
    cv::Mat bgr(image.size(), CV_8UC3);
    image.forEach<cv::Vec4b>([&](const cv::Vec4b& p, const int* at) {
      const float a = p[3] / 255.0f;
      bgr.at<cv::Vec3b>(at[0], at[1]) =
          cv::Vec3b(static_cast<uchar>(p[0] * a + 255 * (1 - a) + 0.5f),
                    static_cast<uchar>(p[1] * a + 255 * (1 - a) + 0.5f),
                    static_cast<uchar>(p[2] * a + 255 * (1 - a) + 0.5f));
    });
    image = bgr;
  }
  std::vector<uchar> out;
  HAIRLAB_CHECK(cv::imencode(".jpg", image, out, {cv::IMWRITE_JPEG_QUALITY, quality}),
                png.string(), ": JPEG encoding failed");
  return std::string(out.begin(), out.end());
}

void FiguresOf(const fs::path& dir, const fs::path& recon_dir, const std::string& title,
               int quality, FigureBytes* bytes, std::ostringstream& os) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  std::vector<fs::path> pngs;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".png") pngs.push_back(e.path());
  std::sort(pngs.begin(), pngs.end());
  if (pngs.empty()) return;
  os << "<h3>" << HtmlEscape(title) << "</h3>\n";
  for (const auto& p : pngs) {
    const std::string jpeg = JpegOf(p, quality);
    bytes->png += static_cast<int64_t>(fs::file_size(p));
    bytes->jpeg += static_cast<int64_t>(jpeg.size());
    ++bytes->count;
    os << "<figure><img src=\"data:image/jpeg;base64," << Base64(jpeg) << "\"><figcaption>"
       << HtmlEscape(fs::relative(p, recon_dir, ec).string()) << "</figcaption></figure>\n";
  }
}

// Sorts a table.sortable by the clicked column: numbers numerically (empty
// and null cells last), text alphabetically; a second click reverses.
const char* kSortScript = R"JS(
document.querySelectorAll('table.sortable').forEach(function (table) {
  const body = table.tBodies[0];
  table.querySelectorAll('thead th').forEach(function (th, col) {
    th.style.cursor = 'pointer';
    th.title = 'sort by this column';
    th.addEventListener('click', function () {
      const up = th.getAttribute('data-sort') !== 'up';
      table.querySelectorAll('thead th').forEach(function (h) { h.removeAttribute('data-sort'); });
      th.setAttribute('data-sort', up ? 'up' : 'down');
      const key = function (row) {
        const t = row.cells[col] ? row.cells[col].textContent.trim() : '';
        const n = Number(t);
        return t === '' || t === 'null' ? null : (isNaN(n) ? t : n);
      };
      const rows = Array.from(body.rows);
      rows.sort(function (a, b) {
        const x = key(a), y = key(b);
        if (x === null || y === null) return x === y ? 0 : (x === null ? 1 : -1);
        const c = typeof x === typeof y ? (x < y ? -1 : x > y ? 1 : 0) : (typeof x === 'number' ? -1 : 1);
        return up ? c : -c;
      });
      rows.forEach(function (r) { body.appendChild(r); });
    });
  });
});
)JS";

std::string Megabytes(int64_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f MB", bytes / 1e6);
  return buf;
}

}  // namespace

void ReconstructionReportOptions::Check() const {
  HAIRLAB_CHECK(jpeg_quality >= 1 && jpeg_quality <= 100, "jpeg_quality must be in [1, 100], got ",
                jpeg_quality);
  view3d.Check();
}

void WriteReconstructionReport(const fs::path& recon_dir, const Json& evaluation,
                               const fs::path& html, const ReconstructionReportOptions& options) {
  options.Check();
  std::ostringstream os;
  os << "<!doctype html><html><head><meta charset=utf-8><title>hairlab reconstruction</title>"
     << kStyle << "</head><body><h1>hairlab reconstruction</h1><p>"
     << HtmlEscape(fs::absolute(recon_dir).string()) << "</p>\n";
  if (options.view3d.enabled) {
    View3dInputs in;
    in.recon_dir = recon_dir;
    in.errors_ply = options.errors_ply;
    in.capture = options.capture;
    if (in.capture.empty() && evaluation.is_object() && evaluation.contains("inputs") &&
        evaluation["inputs"].contains("truth") && evaluation["inputs"]["truth"].is_string())
      in.capture = evaluation["inputs"]["truth"].get<std::string>();
    os << View3dHtml(in, options.view3d);
  }
  if (!evaluation.is_null()) {
    const Json flat = FlattenJson(evaluation);
    os << "<h2>Metrics</h2><table><tr><th>metric</th><th>value</th><th>null model</th></tr>\n";
    for (auto it = flat.begin(); it != flat.end(); ++it) {
      if (it.key().rfind("null_model.", 0) == 0) continue;
      const std::string null_key = "null_model." + it.key().substr(it.key().find('.') + 1);
      os << "<tr><td>" << HtmlEscape(it.key()) << "</td><td>" << Number(it.value()) << "</td><td>";
      if (it.key().rfind("strands.", 0) == 0 && flat.contains(null_key))
        os << Number(flat[null_key]);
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
      os << "<tr><td>" << HtmlEscape(it.key()) << "</td><td>" << Number(it.value()) << "</td></tr>\n";
    os << "</table>\n";
  }
  std::ostringstream figures;
  FigureBytes bytes;
  FiguresOf(recon_dir / "figures", recon_dir, "whole model", options.jpeg_quality, &bytes, figures);
  if (fs::is_directory(recon_dir, ec)) {
    std::vector<fs::path> sensors;
    for (const auto& e : fs::directory_iterator(recon_dir))
      if (e.is_directory() && fs::is_directory(e.path() / "figures")) sensors.push_back(e.path());
    std::sort(sensors.begin(), sensors.end());
    for (const auto& s : sensors)
      FiguresOf(s / "figures", recon_dir, "sensor " + s.filename().string(), options.jpeg_quality,
                &bytes, figures);
  }
  os << "<h2>Figures</h2>\n<p class=note>The " << bytes.count
     << " figures are JPEG (quality " << options.jpeg_quality << ") re-encodings of the PNGs named "
     << "under each, in the reconstruction folder: " << Megabytes(bytes.jpeg) << " here for "
     << Megabytes(bytes.png) << " of PNG. Open the PNGs for pixel-exact figures.</p>\n"
     << figures.str();
  if (fs::exists(recon_dir / "config.json", ec)) {
    os << "<h2>Config</h2><pre>" << HtmlEscape(ReadJsonFile(recon_dir / "config.json").dump(2))
       << "</pre>\n";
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
      if ((k.rfind("strands.", 0) == 0 || k.rfind("sensors.", 0) == 0 ||
           k.rfind("alignment.", 0) == 0) &&
          it.value().is_number() &&
          std::find(metric_keys.begin(), metric_keys.end(), k) == metric_keys.end())
        metric_keys.push_back(k);
    }
  }
  std::sort(metric_keys.begin(), metric_keys.end());
  std::ostringstream os;
  os << "<!doctype html><html><head><meta charset=utf-8><title>hairlab sweep</title>" << kStyle
     << "</head><body><h1>hairlab sweep</h1><p>" << HtmlEscape(fs::absolute(sweep_dir).string()) << ": "
     << rows.size()
     << " rows</p>\n<h2>Best point per "
        "metric</h2><table><tr><th>metric</th><th>best</th><th>options</th></tr>\n";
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
    os << "<tr><td>" << HtmlEscape(k) << "</td><td>" << Number((*best)[k]) << "</td><td>"
       << HtmlEscape((*best)["options"].dump()) << " seed " << (*best)["seed"] << "</td></tr>\n";
  }
  os << "</table>\n";
  // The summary's plots (hairlab sweep writes DIR/summary/ after a run).
  const fs::path plots = sweep_dir / "summary" / "plots";
  std::vector<fs::path> pngs;
  std::error_code ec;
  if (fs::is_directory(plots, ec))
    for (const auto& e : fs::directory_iterator(plots))
      if (e.path().extension() == ".png") pngs.push_back(e.path());
  std::sort(pngs.begin(), pngs.end());
  os << "<h2>Plots</h2>\n";
  if (pngs.empty())
    os << "<p class=note>No plots: " << HtmlEscape(plots.string())
       << " holds none (`hairlab sweep summary --out DIR` writes them; it needs python3 with "
          "matplotlib).</p>\n";
  for (const auto& p : pngs)
    os << "<figure><img src=\"data:image/png;base64," << Base64(ReadFileBytes(p))
       << "\"><figcaption>" << HtmlEscape(fs::relative(p, sweep_dir, ec).string())
       << "</figcaption></figure>\n";
  os << "<h2>Rows</h2><p class=note>Click a column's header to sort by it (again: the other "
        "way).</p><table class=sortable><thead><tr><th>status</th><th>scene</th><th>seed</th>";
  for (const auto& k : option_keys) os << "<th>" << HtmlEscape(k) << "</th>";
  const std::vector<std::string> shown = {"strands.f1.2mm_20deg", "strands.f1.3mm_30deg",
                                          "strands.mean_error_mm.pred_to_true",
                                          "strands.strand_consistency"};
  for (const auto& k : shown) os << "<th>" << HtmlEscape(k) << "</th>";
  os << "</tr></thead><tbody>\n";
  for (const auto& r : rows) {
    os << "<tr><td>" << HtmlEscape(r.value("status", "")) << "</td><td>" << HtmlEscape(r.value("scene", ""))
       << "</td><td>" << r["seed"] << "</td>";
    for (const auto& k : option_keys)
      os << "<td>" << (r["options"].contains(k) ? Number(r["options"][k]) : "") << "</td>";
    for (const auto& k : shown) os << "<td>" << (r.contains(k) ? Number(r[k]) : "") << "</td>";
    os << "</tr>\n";
  }
  os << "</tbody></table>\n<script>" << kSortScript << "</script></body></html>\n";
  AtomicWriteFile(html, os.str());
}

namespace {

bool LowerIsBetter(const std::string& metric) { return metric.find("error") != std::string::npos; }

bool IsMetricKey(const std::string& k) {
  return k.rfind("strands.", 0) == 0 || k.rfind("sensors.", 0) == 0 ||
         k.rfind("alignment.", 0) == 0 || k.rfind("null_model.", 0) == 0;
}

// A factor's value in a row (null when the row does not set it).
Json FactorValue(const Json& row, const std::string& factor) {
  if (factor == "scene") return row.value("scene", Json());
  if (factor.rfind("scene.", 0) == 0) {
    const std::string k = factor.substr(6);
    if (row.contains("scene_options") && row["scene_options"].contains(k))
      return row["scene_options"][k];
    return Json();
  }
  if (row.contains("options") && row["options"].contains(factor)) return row["options"][factor];
  return Json();
}

std::string ValueText(const Json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

// "a=1, b=2" over the factors that tell configurations apart: those that vary
// among the rows, and in a one-at-a-time study only those off the centre.
std::string ConfigLabel(const Json& row, const std::vector<std::string>& factors,
                        const std::set<std::string>& varying, const Json& center) {
  std::string out;
  for (const auto& f : factors) {
    const Json v = FactorValue(row, f);
    if (v.is_null() || !varying.count(f)) continue;
    if (center.contains(f) && center[f] == v) continue;
    out += (out.empty() ? "" : ", ") + f + "=" + ValueText(v);
  }
  return out.empty() ? (center.empty() ? "(base)" : "(centre)") : out;
}

struct SeedStats {
  double mean = 0;
  Json sd;  // null with fewer than two seeds
  int64_t seeds = 0;
  Json per_seed = Json::object();
};

// Mean per seed first, then mean and sample sd over the seeds.
SeedStats OverSeeds(const std::map<int64_t, std::vector<double>>& by_seed) {
  SeedStats s;
  std::vector<double> means;
  for (const auto& [seed, values] : by_seed) {
    double sum = 0;
    for (double v : values) sum += v;
    means.push_back(sum / values.size());
    s.per_seed[std::to_string(seed)] = means.back();
  }
  s.seeds = static_cast<int64_t>(means.size());
  if (means.empty()) return s;
  double sum = 0;
  for (double m : means) sum += m;
  s.mean = sum / means.size();
  if (means.size() >= 2) {
    double ss = 0;
    for (double m : means) ss += (m - s.mean) * (m - s.mean);
    s.sd = std::sqrt(ss / (means.size() - 1));
  }
  return s;
}

std::string Fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.4g", v);
  return buf;
}

std::string MeanSd(const Json& mean, const Json& sd) {
  if (mean.is_null()) return "";
  std::string out = Fmt(mean.get<double>());
  if (!sd.is_null()) out += " ± " + Fmt(sd.get<double>());
  return out;
}

bool ValueLess(const Json& a, const Json& b) {
  if (a.is_number() && b.is_number()) return a.get<double>() < b.get<double>();
  if (a.is_boolean() && b.is_boolean()) return a.get<bool>() > b.get<bool>();  // true first
  return ValueText(a) < ValueText(b);
}

fs::path FindUpward(fs::path start, const fs::path& relative) {
  std::error_code ec;
  start = fs::weakly_canonical(start, ec);
  for (fs::path d = start; !d.empty(); d = d.parent_path()) {
    if (fs::exists(d / relative, ec)) return d / relative;
    if (d == d.root_path()) break;
  }
  return {};
}

fs::path FindPlotScript(const fs::path& sweep_dir, const Json& study) {
  const fs::path rel = fs::path("scripts") / "plot_sweep.py";
  if (const char* env = std::getenv("HAIRLAB_PLOT_SCRIPT"); env != nullptr && *env) return env;
  if (study.is_object() && study.contains("file")) {
    const fs::path p = FindUpward(fs::path(study["file"].get<std::string>()).parent_path(), rel);
    if (!p.empty()) return p;
  }
  if (fs::path p = FindUpward(fs::current_path(), rel); !p.empty()) return p;
  if (fs::path p = FindUpward(sweep_dir, rel); !p.empty()) return p;
  // The build folder's CMakeCache names the source tree the executable came from.
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec && fs::exists(exe.parent_path() / "CMakeCache.txt", ec)) {
    std::istringstream cache(ReadFileBytes(exe.parent_path() / "CMakeCache.txt"));
    const std::string key = "CMAKE_HOME_DIRECTORY:INTERNAL=";
    for (std::string line; std::getline(cache, line);) {
      if (line.rfind(key, 0) == 0) {
        const fs::path p = fs::path(line.substr(key.size())) / rel;
        if (fs::exists(p, ec)) return p;
      }
    }
  }
  return {};
}

// python3 (on PATH, then Debian's) that can import matplotlib, or empty.
fs::path FindPythonWithMatplotlib() {
  std::vector<fs::path> candidates;
  if (const char* path = std::getenv("PATH"); path != nullptr) {
    std::istringstream dirs(path);
    for (std::string d; std::getline(dirs, d, ':');)
      if (!d.empty()) candidates.push_back(fs::path(d) / "python3");
  }
  candidates.push_back("/usr/bin/python3");
  std::set<fs::path> tried;
  for (const auto& c : candidates) {
    std::error_code ec;
    if (!fs::exists(c, ec) || ::access(c.c_str(), X_OK) != 0 || !tried.insert(c).second) continue;
    try {
      if (RunProcess({c.string(), "-c", "import matplotlib"}, "/dev/null") == 0) return c;
    } catch (const std::exception&) {
    }
  }
  return {};
}

}  // namespace

const std::vector<std::string>& DefaultSummaryMetrics() {
  static const std::vector<std::string> kMetrics = {"strands.f1.3mm_30deg",
                                                    "strands.f1.2mm_20deg",
                                                    "strands.precision.3mm_30deg",
                                                    "strands.recall.3mm_30deg",
                                                    "strands.mean_error_mm.pred_to_true",
                                                    "strands.strand_consistency",
                                                    "strands.true_length_covered"};
  return kMetrics;
}

Json SummarizeSweepRows(const std::vector<Json>& rows, const Json& study,
                        std::vector<std::string> metrics) {
  std::vector<const Json*> ok;
  std::set<int64_t> seeds;
  std::set<std::string> scenes;
  std::vector<std::string> factors;
  auto add_factor = [&](const std::string& f) {
    if (std::find(factors.begin(), factors.end(), f) == factors.end()) factors.push_back(f);
  };
  // Axis order of the study first, then whatever the rows add.
  if (study.is_object() && study.contains("axes"))
    for (auto it = study["axes"].begin(); it != study["axes"].end(); ++it)
      for (const std::string& path : LinkedAxisPaths(it.key())) add_factor(path);
  if (study.is_object() && study.contains("sampled"))
    for (const auto& p : study["sampled"]) add_factor(p.get<std::string>());
  for (const auto& r : rows) {
    if (r.value("status", "") != "ok") continue;
    ok.push_back(&r);
    seeds.insert(r.value("seed", int64_t{0}));
    scenes.insert(r.value("scene", ""));
    if (r.contains("options"))
      for (auto it = r["options"].begin(); it != r["options"].end(); ++it) add_factor(it.key());
    if (r.contains("scene_options"))
      for (auto it = r["scene_options"].begin(); it != r["scene_options"].end(); ++it)
        add_factor("scene." + it.key());
  }
  if (scenes.size() > 1) factors.insert(factors.begin(), "scene");

  if (metrics.empty()) {
    for (const auto& m : DefaultSummaryMetrics())
      for (const auto* r : ok)
        if (r->contains(m) && (*r)[m].is_number()) {
          metrics.push_back(m);
          break;
        }
  }
  if (metrics.empty()) {
    std::set<std::string> all;
    for (const auto* r : ok)
      for (auto it = r->begin(); it != r->end(); ++it)
        if (IsMetricKey(it.key()) && it.value().is_number()) all.insert(it.key());
    metrics.assign(all.begin(), all.end());
  }

  Json out;
  out["rows"] = rows.size();
  out["ok"] = ok.size();
  out["failed"] = rows.size() - ok.size();
  out["seeds"] = Json(std::vector<int64_t>(seeds.begin(), seeds.end()));
  const std::string design = study.is_object() ? study.value("design", "grid") : "grid";
  out["design"] = design;
  out["factors"] = factors;
  out["metrics"] = metrics;
  Json lower = Json::object();
  for (const auto& m : metrics) lower[m] = LowerIsBetter(m);
  out["lower_is_better"] = lower;

  const Json center = study.is_object() && design == "one_at_a_time"
                          ? study.value("center", Json::object())
                          : Json::object();
  std::set<std::string> varying;
  for (const auto& f : factors) {
    std::vector<Json> seen;
    for (const auto* r : ok) {
      const Json v = FactorValue(*r, f);
      if (std::find(seen.begin(), seen.end(), v) == seen.end()) seen.push_back(v);
    }
    if (seen.size() > 1) varying.insert(f);
  }

  // Best configurations: each averaged over its seeds.
  std::map<std::string, std::vector<const Json*>> configs;
  std::vector<std::string> config_order;
  for (const auto* r : ok) {
    Json key;
    key["scene"] = scenes.size() > 1 ? r->value("scene", "") : "";
    key["options"] = r->value("options", Json::object());
    key["scene_options"] = r->value("scene_options", Json::object());
    const std::string k = key.dump();
    if (!configs.count(k)) config_order.push_back(k);
    configs[k].push_back(r);
  }
  Json best = Json::object();
  for (const auto& m : metrics) {
    std::vector<Json> ranked;
    for (const auto& k : config_order) {
      std::map<int64_t, std::vector<double>> by_seed;
      for (const auto* r : configs[k])
        if (r->contains(m) && (*r)[m].is_number())
          by_seed[r->value("seed", int64_t{0})].push_back((*r)[m].get<double>());
      if (by_seed.empty()) continue;
      const SeedStats st = OverSeeds(by_seed);
      Json e;
      e["config"] = Json::parse(k);
      e["label"] = ConfigLabel(*configs[k].front(), factors, varying, center);
      e["mean"] = st.mean;
      e["sd"] = st.sd;
      e["seeds"] = st.seeds;
      ranked.push_back(std::move(e));
    }
    const bool lo = LowerIsBetter(m);
    std::stable_sort(ranked.begin(), ranked.end(), [lo](const Json& a, const Json& b) {
      return lo ? a["mean"].get<double>() < b["mean"].get<double>()
                : a["mean"].get<double>() > b["mean"].get<double>();
    });
    best[m] = ranked;
  }
  out["best"] = best;

  // Marginal means per factor value.
  Json effects = Json::array();
  for (const auto& f : factors) {
    std::vector<Json> values;
    for (const auto* r : ok) {
      const Json v = FactorValue(*r, f);
      if (!v.is_null() && std::find(values.begin(), values.end(), v) == values.end())
        values.push_back(v);
    }
    std::stable_sort(values.begin(), values.end(), ValueLess);
    for (const auto& v : values) {
      std::vector<const Json*> selected;
      for (const auto* r : ok) {
        if (FactorValue(*r, f) != v) continue;
        bool at_centre = true;
        for (auto c = center.begin(); c != center.end(); ++c)
          if (c.key() != f && FactorValue(*r, c.key()) != c.value()) at_centre = false;
        if (at_centre) selected.push_back(r);
      }
      for (const auto& m : metrics) {
        std::map<int64_t, std::vector<double>> by_seed;
        double lo = 0, hi = 0;
        int64_t n = 0;
        for (const auto* r : selected) {
          if (!r->contains(m) || !(*r)[m].is_number()) continue;
          const double x = (*r)[m].get<double>();
          lo = n == 0 ? x : std::min(lo, x);
          hi = n == 0 ? x : std::max(hi, x);
          ++n;
          by_seed[r->value("seed", int64_t{0})].push_back(x);
        }
        if (n == 0) continue;
        const SeedStats st = OverSeeds(by_seed);
        Json e;
        e["factor"] = f;
        e["value"] = v;
        e["metric"] = m;
        e["mean"] = st.mean;
        e["sd"] = st.sd;
        e["seeds"] = st.seeds;
        e["rows"] = n;
        e["min"] = lo;
        e["max"] = hi;
        e["per_seed"] = st.per_seed;
        effects.push_back(std::move(e));
      }
    }
  }
  out["effects"] = effects;

  Json timings = Json::object();
  std::map<std::string, std::pair<double, int64_t>> sums;
  for (const auto* r : ok) {
    if (r->contains("seconds") && (*r)["seconds"].is_number()) {
      sums["seconds"].first += (*r)["seconds"].get<double>();
      ++sums["seconds"].second;
    }
    if (!r->contains("timings")) continue;
    for (auto it = (*r)["timings"].begin(); it != (*r)["timings"].end(); ++it) {
      if (!it.value().is_number()) continue;
      sums[it.key()].first += it.value().get<double>();
      ++sums[it.key()].second;
    }
  }
  for (const auto& [k, sn] : sums) timings[k] = sn.first / sn.second;
  out["timings"] = timings;
  return out;
}

fs::path WriteSweepSummary(const fs::path& sweep_dir, const SweepSummaryOptions& options) {
  const std::vector<Json> rows = ReadRows(sweep_dir / "rows.jsonl");
  if (rows.empty())
    Fail(sweep_dir.string(), ": no rows to summarise (rows.jsonl missing or empty)");
  std::error_code ec;
  Json study;
  if (fs::exists(sweep_dir / "study.json", ec)) study = ReadJsonFile(sweep_dir / "study.json");
  const Json s = SummarizeSweepRows(rows, study, options.metrics);
  const fs::path dir = sweep_dir / "summary";
  fs::create_directories(dir);

  // best.csv
  std::string best_csv = "metric,direction,rank,config,mean,sd_over_seeds,seeds\n";
  for (const auto& m : s["metrics"]) {
    const std::string metric = m.get<std::string>();
    int rank = 0;
    for (const auto& e : s["best"][metric]) {
      best_csv += CsvCell(metric) + "," + (LowerIsBetter(metric) ? "lower" : "higher") + "," +
                  std::to_string(++rank) + "," + CsvCell(e["label"]) + "," + CsvCell(e["mean"]) +
                  "," + CsvCell(e["sd"]) + "," + CsvCell(e["seeds"]) + "\n";
    }
  }
  AtomicWriteFile(dir / "best.csv", best_csv);

  // effects.csv
  std::string effects_csv = "factor,value,metric,mean,sd_over_seeds,seeds,rows,min,max,per_seed\n";
  for (const auto& e : s["effects"]) {
    std::string per_seed;
    for (auto it = e["per_seed"].begin(); it != e["per_seed"].end(); ++it)
      per_seed += (per_seed.empty() ? "" : ";") + it.key() + ":" + it.value().dump();
    effects_csv += CsvCell(e["factor"]) + "," + CsvCell(ValueText(e["value"])) + "," +
                   CsvCell(e["metric"]) + "," + CsvCell(e["mean"]) + "," + CsvCell(e["sd"]) + "," +
                   CsvCell(e["seeds"]) + "," + CsvCell(e["rows"]) + "," + CsvCell(e["min"]) + "," +
                   CsvCell(e["max"]) + "," + CsvCell(per_seed) + "\n";
  }
  AtomicWriteFile(dir / "effects.csv", effects_csv);

  // summary.md
  std::ostringstream md;
  const std::string name = study.is_object() ? study.value("name", sweep_dir.filename().string())
                                             : sweep_dir.filename().string();
  std::string seeds_text;
  for (const auto& x : s["seeds"]) seeds_text += (seeds_text.empty() ? "" : ", ") + x.dump();
  md << "# Sweep summary: " << name << "\n\n" << s["ok"].get<int64_t>() << " ok rows";
  if (s["failed"].get<int64_t>() > 0)
    md << " (" << s["failed"].get<int64_t>() << " failed, not counted)";
  md << ", seeds " << seeds_text << ", design " << s["design"].get<std::string>()
     << ". Values are mean ± sd over seeds (each seed's mean first; no sd with one seed). "
     << "↑ higher is better, ↓ lower is better.\n\n## Best points\n\n| metric | rank | "
        "configuration | mean ± sd | seeds |\n"
     << "|---|---|---|---|---|\n";
  for (const auto& m : s["metrics"]) {
    const std::string metric = m.get<std::string>();
    int rank = 0;
    for (const auto& e : s["best"][metric]) {
      if (rank >= options.best_count) break;
      const std::string first = rank == 0 ? metric + (LowerIsBetter(metric) ? " ↓" : " ↑") : "";
      ++rank;
      md << "| " << first << " | " << rank << " | " << e["label"].get<std::string>() << " | "
         << MeanSd(e["mean"], e["sd"]) << " | " << e["seeds"] << " |\n";
    }
  }
  md << "\n## Effect of each parameter\n";
  if (s["design"] == "one_at_a_time")
    md << "\nOne at a time: each value's rows have every other axis at the centre.\n";
  for (const auto& f : s["factors"]) {
    const std::string factor = f.get<std::string>();
    std::vector<Json> values;
    std::map<std::string, std::map<std::string, const Json*>>
        cell;  // value text -> metric -> effect
    for (const auto& e : s["effects"]) {
      if (e["factor"] != factor) continue;
      const std::string vt = ValueText(e["value"]);
      if (!cell.count(vt)) values.push_back(e["value"]);
      cell[vt][e["metric"].get<std::string>()] = &e;
    }
    if (values.empty()) continue;
    md << "\n### " << factor << "\n\n| " << factor << " |";
    for (const auto& m : s["metrics"])
      md << " " << m.get<std::string>() << (LowerIsBetter(m.get<std::string>()) ? " ↓" : " ↑")
         << " |";
    md << " rows |\n|---|";
    for (size_t i = 0; i < s["metrics"].size(); ++i) md << "---|";
    md << "---|\n";
    std::map<std::string, std::pair<double, double>> range;
    for (const auto& v : values) {
      const std::string vt = ValueText(v);
      md << "| " << vt << " |";
      int64_t n = 0;
      for (const auto& m : s["metrics"]) {
        auto it = cell[vt].find(m.get<std::string>());
        if (it == cell[vt].end()) {
          md << " |";
          continue;
        }
        const Json& e = *it->second;
        md << " " << MeanSd(e["mean"], e["sd"]) << " |";
        n = std::max(n, e["rows"].get<int64_t>());
        const double x = e["mean"].get<double>();
        auto r = range.find(m.get<std::string>());
        if (r == range.end())
          range[m.get<std::string>()] = {x, x};
        else
          r->second = {std::min(r->second.first, x), std::max(r->second.second, x)};
      }
      md << " " << n << " |\n";
    }
    md << "| *range of means* |";
    for (const auto& m : s["metrics"]) {
      auto r = range.find(m.get<std::string>());
      md << " " << (r == range.end() ? "" : Fmt(r->second.second - r->second.first)) << " |";
    }
    md << " |\n";
  }
  if (!s["timings"].empty()) {
    md << "\n## Timings (mean per ok point, seconds)\n\n| timing | s |\n|---|---|\n";
    for (auto it = s["timings"].begin(); it != s["timings"].end(); ++it)
      md << "| " << it.key() << " | " << Fmt(it.value().get<double>()) << " |\n";
  }

  if (options.plots) {
    const fs::path script =
        options.plot_script.empty() ? FindPlotScript(sweep_dir, study) : options.plot_script;
    const fs::path python = FindPythonWithMatplotlib();
    if (script.empty() || !fs::exists(script, ec)) {
      LogWarning("sweep summary: no plots (scripts/plot_sweep.py not found; give --plot-script)");
    } else if (python.empty()) {
      LogWarning(
          "sweep summary: no plots (no python3 with matplotlib; Debian: apt-get install "
          "python3-matplotlib)");
    } else {
      const int code =
          RunProcess({python.string(), script.string(), sweep_dir.string()}, dir / "plot.log");
      if (code != 0) {
        LogWarning("sweep summary: plotting failed (exit ", code, "); see ",
                   (dir / "plot.log").string());
      } else if (fs::is_directory(dir / "plots", ec)) {
        std::vector<fs::path> pngs;
        for (const auto& e : fs::directory_iterator(dir / "plots"))
          if (e.path().extension() == ".png") pngs.push_back(e.path());
        std::sort(pngs.begin(), pngs.end());
        if (!pngs.empty()) md << "\n## Plots\n\n";
        for (const auto& p : pngs)
          md << "![" << p.stem().string() << "](plots/" << p.filename().string() << ")\n";
      }
    }
  }
  AtomicWriteFile(dir / "summary.md", md.str());
  return dir;
}

}  // namespace hairlab
