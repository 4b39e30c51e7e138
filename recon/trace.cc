#include "recon/trace.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc.hpp>
#include <unordered_map>

#include "core/error.h"
#include "core/math.h"
#include "recon/mask_box.h"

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

CutLines CutAtKinks(const Polylines2D& polylines, const TraceOptions& options) {
  options.Check();
  if (options.max_kink_deg <= 0) return {polylines};
  const double cos_max = std::cos(Radians(options.max_kink_deg));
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
  return {std::move(out), 0.0, n_cuts};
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

TraceResult TraceRidges(const TraceInputs& inputs, const TraceOptions& options,
                        TraceSummary* summary) {
  options.Check();
  const cv::Mat& ridges = inputs.ridges;
  const cv::Mat& mask = inputs.mask;
  TraceSummary local;
  TraceSummary* sum = summary ? summary : &local;
  StageTimer timer(sum);
  HAIRLAB_CHECK(!ridges.empty() && ridges.type() == CV_8UC1, "trace: ridges must be CV_8UC1");
  HAIRLAB_CHECK(mask.empty() || (mask.type() == CV_8UC1 && mask.size() == ridges.size()),
                "trace: mask must be CV_8UC1 of the ridge image size");
  TraceResult res;
  cv::Mat bin = ridges > 0;
  cv::Mat skel = cv::Mat::zeros(bin.size(), CV_8U);
  // Thin only the ridges' bounding box (thinning sweeps the whole image per pass).
  const cv::Rect box = PaddedMaskBox(bin, 2);
  if (!box.empty()) {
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

  sum->skeleton_pixels = cv::countNonZero(res.skeleton);
  sum->junctions = res.junctions;
  sum->isolated = res.isolated;
  sum->polylines = static_cast<int64_t>(res.polylines.size());
  sum->dropped_short = res.dropped_short;
  if (options.max_field_deviation_deg > 0) {
    // Pieces that follow a crossing or another wisp's edge leave the field.
    CutLines cut = CutAtField(res.polylines, inputs.orientation, options);
    res.polylines = std::move(cut.lines);
    sum->field_cut_px = cut.removed_px;
  }
  sum->polylines_after_field_cut = static_cast<int64_t>(res.polylines.size());
  if (options.max_kink_deg > 0) {
    // A ridge running onto the next wisp bends there.
    CutLines cut = CutAtKinks(res.polylines, options);
    res.polylines = std::move(cut.lines);
    sum->kink_cuts = cut.cuts;
  }
  sum->polylines_after_kink_cut = static_cast<int64_t>(res.polylines.size());
  return res;
}

CutLines CutAtField(const Polylines2D& polylines, const cv::Mat& orientation,
                    const TraceOptions& options) {
  options.Check();
  FieldCut c;
  c.max_deviation_deg = options.max_field_deviation_deg;
  c.tangent_px = options.field_tangent_px;
  c.min_length_px = options.min_length_px;
  c.min_run_px = options.field_min_run_px;
  c.cut_at_peak = options.field_cut_at_peak;
  c.cut_gap_px = options.field_cut_gap_px;
  return SplitAtFieldDisagreement(polylines, orientation, c);
}

namespace {

// The field's orientation at the pixel nearest p; NaN where undefined.
double FieldAt(const cv::Mat& orientation, const Eigen::Vector2f& p) {
  const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
  if (x < 0 || y < 0 || x >= orientation.cols || y >= orientation.rows) return NAN;
  return orientation.at<float>(y, x);
}

}  // namespace

CutLines SplitAtFieldDisagreement(const Polylines2D& lines, const cv::Mat& orientation,
                                  const FieldCut& cut) {
  if (cut.max_deviation_deg <= 0 || orientation.empty()) return {lines};
  HAIRLAB_CHECK(orientation.type() == CV_32FC1, "field check: orientation must be CV_32FC1");
  const double cos_max = std::cos(Radians(cut.max_deviation_deg));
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
  return {std::move(out), removed, 0};
}

}  // namespace hairlab
