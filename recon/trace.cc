#include "recon/trace.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc.hpp>
#include <unordered_map>

#include "core/error.h"

namespace hairlab {
namespace {

// The 8 neighbours in cyclic order (N, NE, E, SE, S, SW, W, NW); 4-neighbours
// have even index.
constexpr std::array<int, 8> kDx = {0, 1, 1, 1, 0, -1, -1, -1};
constexpr std::array<int, 8> kDy = {-1, -1, 0, 1, 1, 1, 0, -1};

inline uchar At(const cv::Mat& m, int x, int y) {
  if (x < 0 || y < 0 || x >= m.cols || y >= m.rows) return 0;
  return m.at<uchar>(y, x);
}

int NeighbourCount(const cv::Mat& b, int x, int y) {
  int n = 0;
  for (int k = 0; k < 8; ++k) n += At(b, x + kDx[k], y + kDy[k]) != 0;
  return n;
}

}  // namespace

void TraceOptions::Check() const {
  if (thinning != "zhang_suen" && thinning != "guo_hall")
    Fail("thinning must be \"zhang_suen\" or \"guo_hall\", got \"", thinning, "\"");
  CheckRange("mask_erode_px", mask_erode_px, 0, 100);
  CheckRange("junction_clear_radius_px", junction_clear_radius_px, 0, 10);
  CheckRange("min_length_px", min_length_px, 0.0, 10000.0);
  CheckRange("max_field_deviation_deg", max_field_deviation_deg, 0.0, 90.0);
  CheckRange("field_tangent_px", field_tangent_px, 1.0, 1000.0);
  CheckRange("field_min_run_px", field_min_run_px, 0.0, 1000.0);
  CheckRange("field_cut_gap_px", field_cut_gap_px, 0.0, 100.0);
  CheckRange("max_kink_deg", max_kink_deg, 0.0, 180.0);
  CheckRange("kink_arc_px", kink_arc_px, 1.0, 1000.0);
  CheckRange("kink_gap_px", kink_gap_px, 0.0, 100.0);
}

std::vector<std::vector<Eigen::Vector2f>> CutAtKinks(
    const std::vector<std::vector<Eigen::Vector2f>>& polylines, const TraceOptions& options,
    int* cuts) {
  options.Check();
  if (options.max_kink_deg <= 0) return polylines;
  const double cos_max = std::cos(options.max_kink_deg * M_PI / 180.0);
  const double L = options.kink_arc_px;
  std::vector<std::vector<Eigen::Vector2f>> out;
  int n_cuts = 0;
  for (const auto& line : polylines) {
    const int n = static_cast<int>(line.size());
    std::vector<double> arc(n, 0.0);
    for (int i = 1; i < n; ++i) arc[i] = arc[i - 1] + (line[i] - line[i - 1]).norm();
    // Cosine of the turn at each point with a full chord on both sides.
    std::vector<double> cosine(n, 1.0);
    int a = 0, b = 0;
    for (int i = 0; i < n; ++i) {
      while (a + 1 < i && arc[i] - arc[a + 1] >= L) ++a;
      while (b < n && arc[b] - arc[i] < L) ++b;
      if (arc[i] - arc[a] < L || b >= n) continue;
      const Eigen::Vector2f u = line[i] - line[a], v = line[b] - line[i];
      cosine[i] = u.dot(v) / (u.norm() * v.norm() + 1e-12f);
    }
    // Runs over the limit: keep everything but kink_gap_px around each run's sharpest point.
    std::vector<uint8_t> ok(n, 1);
    for (int i = 0; i < n;) {
      if (cosine[i] >= cos_max) {
        ++i;
        continue;
      }
      const int r0 = i;
      while (i < n && cosine[i] < cos_max) ++i;
      const int peak = static_cast<int>(std::min_element(cosine.begin() + r0, cosine.begin() + i) -
                                        cosine.begin());
      ++n_cuts;
      for (int k = 0; k < n; ++k)
        if (std::abs(arc[k] - arc[peak]) <= 0.5 * options.kink_gap_px) ok[k] = 0;
      ok[peak] = 0;
    }
    for (int i = 0; i < n;) {
      const int s0 = i;
      while (i < n && ok[i]) ++i;
      if (i - s0 >= 2 && arc[i - 1] - arc[s0] >= options.min_length_px)
        out.emplace_back(line.begin() + s0, line.begin() + i);
      while (i < n && !ok[i]) ++i;
    }
  }
  if (cuts) *cuts += n_cuts;
  return out;
}

int CrossingNumber(const cv::Mat& b, int x, int y) {
  int changes = 0;
  for (int k = 0; k < 8; ++k) {
    const bool a = At(b, x + kDx[k], y + kDy[k]) != 0;
    const bool c = At(b, x + kDx[(k + 1) % 8], y + kDy[(k + 1) % 8]) != 0;
    changes += a != c;
  }
  return changes / 2;
}

TraceResult TraceRidges(const cv::Mat& ridges, const cv::Mat& mask, const TraceOptions& options,
                        StageSummary* summary) {
  options.Check();
  StageSummary local;
  StageSummary* sum = summary ? summary : &local;
  sum->name = "trace";
  StageTimer timer(sum);
  HAIRLAB_CHECK(!ridges.empty() && ridges.type() == CV_8UC1, "trace: ridges must be CV_8UC1");
  HAIRLAB_CHECK(mask.empty() || (mask.type() == CV_8UC1 && mask.size() == ridges.size()),
                "trace: mask must be CV_8UC1 of the ridge image size");
  TraceResult res;
  cv::Mat bin = ridges > 0;
  cv::Mat skel = cv::Mat::zeros(bin.size(), CV_8U);
  // Thin only the ridges' bounding box (thinning sweeps the whole image per pass).
  std::vector<cv::Point> on;
  cv::findNonZero(bin, on);
  if (!on.empty()) {
    cv::Rect box = cv::boundingRect(on);
    box.x -= 2;
    box.y -= 2;
    box.width += 4;
    box.height += 4;
    box &= cv::Rect(0, 0, bin.cols, bin.rows);
    cv::Mat thin;
    cv::ximgproc::thinning(bin(box), thin,
                           options.thinning == "guo_hall" ? cv::ximgproc::THINNING_GUOHALL
                                                          : cv::ximgproc::THINNING_ZHANGSUEN);
    thin.copyTo(skel(box));
  }
  if (!mask.empty()) {
    cv::Mat m = mask > 0;
    if (options.mask_erode_px > 0) {
      const int r = options.mask_erode_px;
      cv::erode(m, m, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * r + 1, 2 * r + 1}));
    }
    skel &= m;
  }
  res.skeleton = skel.clone();

  // Junctions (CN >= 3) found on the unmodified skeleton, then cleared.
  std::vector<cv::Point> pts;
  cv::findNonZero(skel, pts);
  std::vector<cv::Point> junctions;
  for (const auto& p : pts)
    if (CrossingNumber(skel, p.x, p.y) >= 3) junctions.push_back(p);
  const int jr = options.junction_clear_radius_px;
  for (const auto& p : junctions) {
    const cv::Rect r =
        cv::Rect(p.x - jr, p.y - jr, 2 * jr + 1, 2 * jr + 1) & cv::Rect(0, 0, skel.cols, skel.rows);
    skel(r).setTo(0);
  }
  res.junctions = static_cast<int>(junctions.size());
  // Isolated pixels.
  cv::findNonZero(skel, pts);
  for (const auto& p : pts)
    if (NeighbourCount(skel, p.x, p.y) == 0) {
      skel.at<uchar>(p.y, p.x) = 0;
      ++res.isolated;
    }

  // Trace: from every end (at most one neighbour, or CN 1) first, then loops.
  cv::Mat visited = cv::Mat::zeros(skel.size(), CV_8U);
  cv::findNonZero(skel, pts);
  auto walk = [&](cv::Point start) {
    std::vector<Eigen::Vector2f> line;
    cv::Point p = start;
    visited.at<uchar>(p.y, p.x) = 1;
    line.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y));
    for (;;) {
      int next = -1;
      for (int pass = 0; pass < 2 && next < 0; ++pass) {
        for (int k = pass; k < 8; k += 2) {  // 4-neighbours first, then diagonals
          const int x = p.x + kDx[k], y = p.y + kDy[k];
          if (At(skel, x, y) && !At(visited, x, y)) {
            next = k;
            break;
          }
        }
      }
      if (next < 0) break;
      p = {p.x + kDx[next], p.y + kDy[next]};
      visited.at<uchar>(p.y, p.x) = 1;
      line.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y));
    }
    return line;
  };
  auto length = [](const std::vector<Eigen::Vector2f>& l) {
    double s = 0;
    for (size_t i = 1; i < l.size(); ++i) s += (l[i] - l[i - 1]).norm();
    return s;
  };
  auto keep = [&](std::vector<Eigen::Vector2f> line) {
    if (line.size() < 2 || length(line) < options.min_length_px) {
      ++res.dropped_short;
      return;
    }
    res.polylines.push_back(std::move(line));
  };
  for (const auto& p : pts) {
    if (visited.at<uchar>(p.y, p.x)) continue;
    if (NeighbourCount(skel, p.x, p.y) <= 1 || CrossingNumber(skel, p.x, p.y) == 1) keep(walk(p));
  }
  for (const auto& p : pts)
    if (!visited.at<uchar>(p.y, p.x)) keep(walk(p));

  sum->Count("skeleton_pixels", cv::countNonZero(res.skeleton));
  sum->Count("junctions", res.junctions);
  sum->Count("isolated", res.isolated);
  sum->Count("polylines", static_cast<double>(res.polylines.size()));
  sum->Count("dropped_short", res.dropped_short);
  return res;
}

void StreamlineOptions::Check() const {
  CheckRange("streamlines.separation_px", separation_px, 0.5, 100.0);
  CheckRange("streamlines.test_share", test_share, 0.05, 1.0);
  CheckRange("streamlines.step_px", step_px, 0.1, 10.0);
  CheckRange("streamlines.min_confidence", min_confidence, 0.0, 1.0);
  CheckRange("streamlines.max_turn_deg", max_turn_deg, 0.1, 90.0);
  CheckRange("streamlines.min_length_px", min_length_px, 0.0, 100000.0);
  CheckRange("streamlines.max_length_px", max_length_px, 1.0, 1e6);
  CheckRange("streamlines.mask_erode_px", mask_erode_px, 0, 100);
  CheckRange("streamlines.max_field_deviation_deg", max_field_deviation_deg, 0.0, 90.0);
  CheckRange("streamlines.field_tangent_px", field_tangent_px, 1.0, 1000.0);
  CheckRange("streamlines.min_piece_px", min_piece_px, 0.0, 100000.0);
}

std::vector<std::vector<Eigen::Vector2f>> CutAtField(
    const std::vector<std::vector<Eigen::Vector2f>>& polylines, const cv::Mat& orientation,
    const TraceOptions& options, double* cut_px) {
  options.Check();
  FieldCut c;
  c.max_deviation_deg = options.max_field_deviation_deg;
  c.tangent_px = options.field_tangent_px;
  c.min_length_px = options.min_length_px;
  c.min_run_px = options.field_min_run_px;
  c.cut_at_peak = options.field_cut_at_peak;
  c.cut_gap_px = options.field_cut_gap_px;
  return SplitAtFieldDisagreement(polylines, orientation, c, cut_px);
}

std::vector<std::vector<Eigen::Vector2f>> SplitAtFieldDisagreement(
    const std::vector<std::vector<Eigen::Vector2f>>& lines, const cv::Mat& orientation,
    double max_deviation_deg, double tangent_px, double min_length_px, double* removed_px) {
  FieldCut c;
  c.max_deviation_deg = max_deviation_deg;
  c.tangent_px = tangent_px;
  c.min_length_px = min_length_px;
  return SplitAtFieldDisagreement(lines, orientation, c, removed_px);
}

namespace {

// The field's orientation at the pixel nearest p; NaN where undefined.
double FieldAt(const cv::Mat& orientation, const Eigen::Vector2f& p) {
  const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
  if (x < 0 || y < 0 || x >= orientation.cols || y >= orientation.rows) return NAN;
  return orientation.at<float>(y, x);
}

}  // namespace

std::vector<std::vector<Eigen::Vector2f>> SplitAtFieldDisagreement(
    const std::vector<std::vector<Eigen::Vector2f>>& lines, const cv::Mat& orientation,
    const FieldCut& cut, double* removed_px) {
  if (cut.max_deviation_deg <= 0 || orientation.empty()) return lines;
  HAIRLAB_CHECK(orientation.type() == CV_32FC1, "field check: orientation must be CV_32FC1");
  const double cos_max = std::cos(cut.max_deviation_deg * M_PI / 180.0);
  std::vector<std::vector<Eigen::Vector2f>> out;
  double removed = 0;
  for (const auto& line : lines) {
    const int n = static_cast<int>(line.size());
    std::vector<double> arc(n, 0.0);
    for (int i = 1; i < n; ++i) arc[i] = arc[i - 1] + (line[i] - line[i - 1]).norm();
    std::vector<uint8_t> ok(n, 1);
    std::vector<double> cosine(n, 1.0);  // |cos| of the deviation
    int a = 0, b = 0;
    for (int i = 0; i < n; ++i) {
      // Chord over tangent_px of arc centred on i (shorter at the ends).
      while (a < i && arc[i] - arc[a] > 0.5 * cut.tangent_px) ++a;
      while (b + 1 < n && arc[b + 1] - arc[i] <= 0.5 * cut.tangent_px) ++b;
      const Eigen::Vector2f t = line[b] - line[a];
      if (t.norm() == 0) continue;
      const double th = FieldAt(orientation, line[i]);
      if (!std::isfinite(th)) continue;
      cosine[i] = std::abs(t.x() * std::cos(th) + t.y() * std::sin(th)) / t.norm();
      ok[i] = cosine[i] >= cos_max;
    }
    if (cut.min_run_px > 0 || cut.cut_at_peak) {
      for (int i = 0; i < n;) {
        if (ok[i]) {
          ++i;
          continue;
        }
        const int r0 = i;
        while (i < n && !ok[i]) ++i;
        // The run's arc length: from the last agreeing point before it to
        // the first after it (a single point is a run of about a pixel).
        const double run = arc[std::min(i, n - 1)] - arc[std::max(r0 - 1, 0)];
        if (run < cut.min_run_px) {
          std::fill(ok.begin() + r0, ok.begin() + i, 1);
        } else if (cut.cut_at_peak) {
          const int peak = static_cast<int>(
              std::min_element(cosine.begin() + r0, cosine.begin() + i) - cosine.begin());
          for (int k = r0; k < i; ++k) ok[k] = std::abs(arc[k] - arc[peak]) > 0.5 * cut.cut_gap_px;
        }
      }
    }
    int i = 0;
    while (i < n) {
      const int s0 = i;
      while (i < n && ok[i]) ++i;
      if (i - s0 >= 2 && arc[i - 1] - arc[s0] >= cut.min_length_px)
        out.emplace_back(line.begin() + s0, line.begin() + i);
      else if (i > s0)
        removed += arc[i - 1] - arc[s0];
      const int r0 = i;
      while (i < n && !ok[i]) ++i;
      if (i > r0) removed += arc[std::min(i, n - 1)] - arc[r0];
    }
  }
  if (removed_px) *removed_px += removed;
  return out;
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

std::vector<std::vector<Eigen::Vector2f>> TraceStreamlines(
    const cv::Mat& orientation, const cv::Mat& confidence, const cv::Mat& mask,
    const std::vector<std::vector<Eigen::Vector2f>>& existing, const StreamlineOptions& options,
    StageSummary* summary) {
  options.Check();
  StageSummary local;
  StageSummary* sum = summary ? summary : &local;
  sum->name = "streamlines";
  sum->enabled = options.enabled;
  StageTimer timer(sum);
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
  const double cos_turn = std::cos(options.max_turn_deg * M_PI / 180.0);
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
  sum->Count("seeds", static_cast<double>(seeds));
  sum->Count("lines", static_cast<double>(out.size()));
  sum->Count("length_px", total);
  return out;
}

}  // namespace hairlab
