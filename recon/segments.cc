#include "recon/segments.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace hairlab {
namespace {

// Cubic B-spline basis values at t in [0, 1] on the clamped uniform knot
// vector with `spans` spans: `spans + 3` functions.
void CubicBasis(double t, int spans, std::vector<double>* out) {
  const int p = 3, n = spans + p;  // number of basis functions
  std::vector<double> knots(n + p + 1);
  for (int i = 0; i < static_cast<int>(knots.size()); ++i)
    knots[i] = std::clamp(static_cast<double>(i - p) / spans, 0.0, 1.0);
  t = std::clamp(t, 0.0, 1.0);
  // Degree 0: the span holding t (the last span includes t = 1).
  std::vector<double> b(n + p, 0.0);
  for (int i = 0; i < n + p; ++i) {
    if ((t >= knots[i] && t < knots[i + 1]) || (t == 1.0 && knots[i] < 1.0 && knots[i + 1] == 1.0))
      b[i] = 1.0;
  }
  for (int d = 1; d <= p; ++d) {
    for (int i = 0; i + d < n + p; ++i) {
      double v = 0;
      const double l = knots[i + d] - knots[i], r = knots[i + d + 1] - knots[i + 1];
      if (l > 0) v += (t - knots[i]) / l * b[i];
      if (r > 0) v += (knots[i + d + 1] - t) / r * b[i + 1];
      b[i] = v;
    }
  }
  out->assign(b.begin(), b.begin() + n);
}

double Length(const std::vector<Eigen::Vector2f>& l) {
  double s = 0;
  for (size_t i = 1; i < l.size(); ++i) s += (l[i] - l[i - 1]).norm();
  return s;
}

// Points at equal arc length fractions along a dense polyline.
std::array<Eigen::Vector2f, kControlPointsPerSegment> EqualArcSamples(
    const std::vector<Eigen::Vector2f>& dense) {
  std::array<Eigen::Vector2f, kControlPointsPerSegment> out;
  std::vector<double> cum(dense.size(), 0.0);
  for (size_t i = 1; i < dense.size(); ++i) cum[i] = cum[i - 1] + (dense[i] - dense[i - 1]).norm();
  const double total = cum.back();
  size_t j = 0;
  for (int k = 0; k < kControlPointsPerSegment; ++k) {
    const double s = total * k / (kControlPointsPerSegment - 1);
    while (j + 1 < dense.size() - 1 && cum[j + 1] < s) ++j;
    if (dense.size() == 1 || total <= 0) {
      out[k] = dense.front();
      continue;
    }
    const size_t j1 = std::min(j + 1, dense.size() - 1);
    const double seg = cum[j1] - cum[j];
    const double f = seg > 0 ? std::clamp((s - cum[j]) / seg, 0.0, 1.0) : 0.0;
    out[k] = dense[j] + static_cast<float>(f) * (dense[j1] - dense[j]);
  }
  return out;
}

}  // namespace

void SegmentOptions::Check() const {
  if (head_rule != "crown" && head_rule != "image_up" && head_rule != "none")
    Fail("head_rule must be \"crown\", \"image_up\" or \"none\", got \"", head_rule, "\"");
  CheckRange("crown_rows_share", crown_rows_share, 0.0, 1.0);
  CheckRange("span_length_px", span_length_px, 2.0, 10000.0);
}

Eigen::Vector2f CrownPoint(const cv::Mat& mask, const SegmentOptions& options) {
  if (mask.empty()) return {0.f, 0.f};
  int top = -1, bottom = -1;
  for (int y = 0; y < mask.rows; ++y) {
    if (cv::countNonZero(mask.row(y)) > 0) {
      if (top < 0) top = y;
      bottom = y;
    }
  }
  if (top < 0) return {mask.cols / 2.f, 0.f};
  const int last = top + static_cast<int>(options.crown_rows_share * (bottom - top));
  double sx = 0, n = 0;
  for (int y = top; y <= last; ++y) {
    const uchar* p = mask.ptr<uchar>(y);
    for (int x = 0; x < mask.cols; ++x)
      if (p[x]) {
        sx += x;
        n += 1;
      }
  }
  return {static_cast<float>(sx / n), static_cast<float>(top)};
}

bool HeadIsLast(const std::vector<Eigen::Vector2f>& polyline, const Eigen::Vector2f& crown,
                const SegmentOptions& options) {
  if (polyline.size() < 2 || options.head_rule == "none") return false;
  if (options.head_rule == "image_up") return polyline.back().y() < polyline.front().y();
  return (polyline.back() - crown).squaredNorm() < (polyline.front() - crown).squaredNorm();
}

std::array<Eigen::Vector2f, kControlPointsPerSegment> FitControlPoints(
    const std::vector<Eigen::Vector2f>& polyline, const SegmentOptions& options) {
  HAIRLAB_CHECK(!polyline.empty(), "segments: empty polyline");
  const double total = Length(polyline);
  int spans = std::max(1, static_cast<int>(std::lround(total / options.span_length_px)));
  spans = std::min(spans, std::max(1, static_cast<int>(polyline.size()) - 3));
  const int n = spans + 3;
  if (static_cast<int>(polyline.size()) < n || total <= 0) return EqualArcSamples(polyline);
  // Chord-length parameters.
  std::vector<double> t(polyline.size(), 0.0);
  for (size_t i = 1; i < polyline.size(); ++i)
    t[i] = t[i - 1] + (polyline[i] - polyline[i - 1]).norm() / total;
  Eigen::MatrixXd A(polyline.size(), n);
  Eigen::MatrixXd b(polyline.size(), 2);
  std::vector<double> basis;
  for (size_t i = 0; i < polyline.size(); ++i) {
    CubicBasis(t[i], spans, &basis);
    for (int j = 0; j < n; ++j) A(i, j) = basis[j];
    b(i, 0) = polyline[i].x();
    b(i, 1) = polyline[i].y();
  }
  const Eigen::MatrixXd ctrl = A.colPivHouseholderQr().solve(b);
  // Dense samples of the spline, then 10 points at equal arc length.
  const int m = std::max(50, static_cast<int>(total * 2));
  std::vector<Eigen::Vector2f> dense(m + 1);
  for (int k = 0; k <= m; ++k) {
    CubicBasis(static_cast<double>(k) / m, spans, &basis);
    Eigen::Vector2d p = Eigen::Vector2d::Zero();
    for (int j = 0; j < n; ++j) p += basis[j] * ctrl.row(j).transpose();
    dense[k] = p.cast<float>();
  }
  return EqualArcSamples(dense);
}

std::vector<Segment2D> MakeSegments(const std::vector<std::vector<Eigen::Vector2f>>& polylines,
                                    const cv::Mat& mask, const SegmentOptions& options,
                                    SegmentsSummary* summary) {
  options.Check();
  SegmentsSummary local;
  SegmentsSummary* sum = summary ? summary : &local;
  StageTimer timer(sum);
  const Eigen::Vector2f crown = CrownPoint(mask, options);
  std::vector<Segment2D> out;
  out.reserve(polylines.size());
  int flipped = 0;
  for (const auto& line : polylines) {
    if (line.size() < 2) continue;
    Segment2D s;
    s.id = static_cast<int>(out.size());
    s.polyline = line;
    if (HeadIsLast(line, crown, options)) {
      std::reverse(s.polyline.begin(), s.polyline.end());
      ++flipped;
    }
    s.control_points = FitControlPoints(s.polyline, options);
    out.push_back(std::move(s));
  }
  sum->segments = static_cast<int64_t>(out.size());
  sum->flipped = flipped;
  sum->crown_x = crown.x();
  sum->crown_y = crown.y();
  return out;
}

}  // namespace hairlab
