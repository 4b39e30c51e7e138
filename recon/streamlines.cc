#include "recon/streamlines.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/math.h"

namespace hairlab {

void StreamlineOptions::Check() const {
  CheckRange("separation_px", separation_px, 0.5, 100.0);
  CheckRange("test_share", test_share, 0.05, 1.0);
  CheckRange("step_px", step_px, 0.1, 10.0);
  CheckRange("min_confidence", min_confidence, 0.0, 1.0);
  CheckRange("max_turn_deg", max_turn_deg, 0.1, 90.0);
  CheckRange("min_length_px", min_length_px, 0.0, 100000.0);
  CheckRange("max_length_px", max_length_px, 1.0, 1e6);
  CheckRange("mask_erode_px", mask_erode_px, 0, 100);
  CheckRange("max_field_deviation_deg", max_field_deviation_deg, 0.0, 90.0);
  CheckRange("field_tangent_px", field_tangent_px, 1.0, 1000.0);
  CheckRange("min_piece_px", min_piece_px, 0.0, 100000.0);
}

namespace {

// Points of lines in cells of the separation, with their line id and their
// order along the line.
class LineGrid {
 public:
  explicit LineGrid(double cell) : inv_(1.0 / cell) {}
  void Add(const Eigen::Vector2f& p, int line, int order = 0) {
    cells_[Key(p)].push_back({p, line, order});
  }
  // Whether a point lies within `r` (<= cell) of p, other than those of line
  // `self` fewer than `gap` steps from `order` along it.
  bool Near(const Eigen::Vector2f& p, double r, int self, int order = 0, int gap = 0) const {
    const int cx = static_cast<int>(std::floor(p.x() * inv_)),
              cy = static_cast<int>(std::floor(p.y() * inv_));
    const float r2 = static_cast<float>(r * r);
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        auto it = cells_.find(KeyOf(cx + dx, cy + dy));
        if (it == cells_.end()) continue;
        for (const Entry& e : it->second) {
          if (e.line == self && std::abs(e.order - order) < gap) continue;
          if ((e.p - p).squaredNorm() < r2) return true;
        }
      }
    return false;
  }

 private:
  struct Entry {
    Eigen::Vector2f p;
    int line, order;
  };
  static uint64_t KeyOf(int x, int y) {
    return (static_cast<uint64_t>(static_cast<uint32_t>(x)) << 32) | static_cast<uint32_t>(y);
  }
  uint64_t Key(const Eigen::Vector2f& p) const {
    return KeyOf(static_cast<int>(std::floor(p.x() * inv_)),
                 static_cast<int>(std::floor(p.y() * inv_)));
  }
  double inv_;
  std::unordered_map<uint64_t, std::vector<Entry>> cells_;
};

// Direction of the field at p (bilinear in doubled angles), turned to agree
// with `prev`; false where no defined neighbour or the neighbours cancel.
bool FieldDirection(const cv::Mat& theta, const cv::Mat& conf, const cv::Mat& mask, double min_conf,
                    const Eigen::Vector2f& p, const Eigen::Vector2f& prev, Eigen::Vector2f* dir) {
  const int x0 = static_cast<int>(std::floor(p.x())), y0 = static_cast<int>(std::floor(p.y()));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= theta.cols || y0 + 1 >= theta.rows) return false;
  // The nearest pixel must be on the mask.
  const int xn = static_cast<int>(std::lround(p.x())), yn = static_cast<int>(std::lround(p.y()));
  if (!mask.at<uchar>(yn, xn)) return false;
  if (!conf.empty() && conf.at<float>(yn, xn) < min_conf) return false;
  const float fx = p.x() - x0, fy = p.y() - y0;
  double c = 0, s = 0;
  for (int dy = 0; dy <= 1; ++dy)
    for (int dx = 0; dx <= 1; ++dx) {
      const float t = theta.at<float>(y0 + dy, x0 + dx);
      if (!std::isfinite(t)) continue;
      const double w = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
      c += w * std::cos(2.0 * t), s += w * std::sin(2.0 * t);
    }
  if (std::hypot(c, s) < 1e-3) return false;
  const double a = 0.5 * std::atan2(s, c);
  Eigen::Vector2f d(static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a)));
  if (d.dot(prev) < 0) d = -d;
  *dir = d;
  return true;
}

}  // namespace

Polylines2D TraceStreamlines(const StreamlineInputs& inputs, const Polylines2D& existing,
                             const StreamlineOptions& options, StreamlineSummary* summary) {
  options.Check();
  const cv::Mat& orientation = inputs.orientation;
  const cv::Mat& confidence = inputs.confidence;
  const cv::Mat& mask = inputs.mask;
  StreamlineSummary local;
  StreamlineSummary* sum = summary ? summary : &local;
  sum->enabled = options.enabled;
  std::vector<std::vector<Eigen::Vector2f>> out;
  if (!options.enabled || orientation.empty()) return out;
  HAIRLAB_CHECK(orientation.type() == CV_32FC1, "streamlines: orientation must be CV_32FC1");
  HAIRLAB_CHECK(confidence.empty() ||
                    (confidence.type() == CV_32FC1 && confidence.size() == orientation.size()),
                "streamlines: confidence must be CV_32FC1 of the orientation's size");
  HAIRLAB_CHECK(mask.empty() || (mask.type() == CV_8UC1 && mask.size() == orientation.size()),
                "streamlines: mask must be CV_8UC1 of the orientation's size");
  cv::Mat m = mask.empty() ? cv::Mat(orientation == orientation) : cv::Mat(mask > 0);
  m &= (orientation == orientation);  // NaN != NaN
  if (options.mask_erode_px > 0) {
    const int r = options.mask_erode_px;
    cv::erode(m, m, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * r + 1, 2 * r + 1}));
  }
  const double sep = options.separation_px, dtest = options.test_share * sep;
  LineGrid grid(sep);
  // The given lines, sampled at about a pixel.
  for (const auto& line : existing)
    for (size_t i = 0; i < line.size(); ++i) {
      grid.Add(line[i], -1);
      if (i + 1 < line.size()) {
        const Eigen::Vector2f d = line[i + 1] - line[i];
        const int n = static_cast<int>(std::ceil(d.norm()));
        for (int k = 1; k < n; ++k) grid.Add(line[i] + d * (static_cast<float>(k) / n), -1);
      }
    }
  const float h = static_cast<float>(options.step_px);
  const double cos_turn = std::cos(Radians(options.max_turn_deg));
  const int max_steps = static_cast<int>(options.max_length_px / options.step_px);
  int64_t seeds = 0;
  double total = 0;
  // A line also stops where it comes back onto itself (a closed field line,
  // a spiral), farther along it than a few separations.
  const int self_gap = static_cast<int>(std::ceil(3 * sep / options.step_px));
  auto trace_one_way = [&](const Eigen::Vector2f& seed, Eigen::Vector2f dir, int sense,
                           LineGrid* own) {
    std::vector<Eigen::Vector2f> pts;
    Eigen::Vector2f p = seed;
    for (int k = 0; k < max_steps; ++k) {
      Eigen::Vector2f d1, d2;
      if (!FieldDirection(orientation, confidence, m, options.min_confidence, p, dir, &d1)) break;
      const Eigen::Vector2f mid = p + 0.5f * h * d1;
      if (!FieldDirection(orientation, confidence, m, options.min_confidence, mid, d1, &d2)) break;
      if (d2.dot(dir) < cos_turn) break;
      const Eigen::Vector2f q = p + h * d2;
      const int qx = static_cast<int>(std::lround(q.x())),
                qy = static_cast<int>(std::lround(q.y()));
      if (qx < 0 || qy < 0 || qx >= m.cols || qy >= m.rows || !m.at<uchar>(qy, qx)) break;
      if (grid.Near(q, dtest, -2)) break;
      if (own->Near(q, dtest, 0, sense * (k + 1), self_gap)) break;
      own->Add(q, 0, sense * (k + 1));
      pts.push_back(q);
      p = q;
      dir = d2;
    }
    return pts;
  };
  const int step = std::max(1, static_cast<int>(std::lround(sep)));
  for (int y = 0; y < m.rows; y += step)
    for (int x = 0; x < m.cols; x += step) {
      if (!m.at<uchar>(y, x)) continue;
      const Eigen::Vector2f seed(static_cast<float>(x), static_cast<float>(y));
      if (grid.Near(seed, sep, -2)) continue;  // -2: every line counts
      Eigen::Vector2f d0;
      if (!FieldDirection(orientation, confidence, m, options.min_confidence, seed,
                          Eigen::Vector2f(1, 0), &d0))
        continue;
      ++seeds;
      const int self = static_cast<int>(out.size());
      LineGrid own(sep);
      own.Add(seed, 0, 0);
      std::vector<Eigen::Vector2f> back = trace_one_way(seed, -d0, -1, &own);
      std::vector<Eigen::Vector2f> fwd = trace_one_way(seed, d0, 1, &own);
      std::vector<Eigen::Vector2f> line(back.rbegin(), back.rend());
      line.push_back(seed);
      line.insert(line.end(), fwd.begin(), fwd.end());
      const double len = h * static_cast<double>(line.size() - 1);
      if (line.size() < 2 || len < options.min_length_px) continue;
      for (const auto& q : line) grid.Add(q, self);
      total += len;
      out.push_back(std::move(line));
    }
  sum->seeds = seeds;
  sum->lines = static_cast<int64_t>(out.size());
  sum->length_px = total;
  return out;
}

Strands2D ComputeStreamlines(const StreamlineInputs& inputs, const StreamlineOptions& options,
                             StreamlineSummary* summary) {
  options.Check();
  HAIRLAB_CHECK(inputs.strands != nullptr, "streamlines: no strands given");
  StreamlineSummary local;
  StreamlineSummary* sum = summary ? summary : &local;
  sum->enabled = options.enabled;
  StageTimer timer(sum);
  const Strands2D& in = *inputs.strands;
  sum->strands_in = static_cast<int64_t>(in.strands.size());
  Strands2D out;
  out.sensor = in.sensor;
  out.image_width = in.image_width;
  out.image_height = in.image_height;
  if (!options.enabled) {
    out.strands = in.strands;
    return out;
  }
  Polylines2D traced;
  traced.reserve(in.strands.size());
  for (const Strand2D& s : in.strands) traced.push_back(s.polyline);
  FieldCut cut;
  cut.max_deviation_deg = options.max_field_deviation_deg;
  cut.tangent_px = options.field_tangent_px;
  cut.min_length_px = options.min_piece_px;
  CutLines kept = SplitAtFieldDisagreement(traced, inputs.orientation, cut);
  sum->pieces = static_cast<int64_t>(kept.lines.size());
  sum->cut_px = kept.removed_px;
  Polylines2D streamlines = TraceStreamlines(inputs, kept.lines, options, sum);
  out.strands.reserve(kept.lines.size() + streamlines.size());
  for (auto* lines : {&kept.lines, &streamlines})
    for (auto& line : *lines) {
      Strand2D s;
      s.id = static_cast<int>(out.strands.size());
      s.polyline = std::move(line);
      out.strands.push_back(std::move(s));
    }
  return out;
}

}  // namespace hairlab
