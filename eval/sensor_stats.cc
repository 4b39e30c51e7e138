#include "eval/sensor_stats.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Dense>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace hairlab {
namespace {

constexpr double kDiscontinuityMm = 100.0;  // 3x3 range that makes a discontinuity
constexpr double kFlyingMm = 30.0;          // distance from both extremes that makes it flying
constexpr int kBlock = 9;                   // plane-fit block side, pixels
constexpr double kMaxResidualMm = 10.0;     // blocks with a larger residual are not planes
constexpr double kBinMm = 500.0;
constexpr double kFirstBinMm = 500.0, kLastBinMm = 4500.0;
constexpr int kStepMm = 500;  // neighbours this far apart make a step pixel
// Upper edges of the jump bins of the flying share (the last is open).
constexpr double kJumpEdgesMm[] = {200.0, 300.0, 500.0, 1000.0, 2000.0, 1e9};

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  const double hi = v[mid];
  if (v.size() % 2) return hi;
  return 0.5 * (hi + *std::max_element(v.begin(), v.begin() + mid));
}

// Bilinear sample of a CV_32FC1 image; false outside.
bool Sample(const cv::Mat& img, double x, double y, double* out) {
  if (x < 0 || y < 0 || x > img.cols - 1.001 || y > img.rows - 1.001) return false;
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double fx = x - x0, fy = y - y0;
  const float* r0 = img.ptr<float>(y0);
  const float* r1 = img.ptr<float>(y0 + 1);
  *out = (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) +
         fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
  return true;
}

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

}  // namespace

const PlaneSigmaBin* DepthRealismStats::Bin(double depth_mm) const {
  for (const auto& b : plane_sigma)
    if (depth_mm >= b.lo_mm && depth_mm < b.hi_mm) return &b;
  return nullptr;
}

DepthRealismStats MeasureDepthRealism(const cv::Mat& depth_mm) {
  HAIRLAB_CHECK(depth_mm.type() == CV_16UC1 && !depth_mm.empty(),
                "MeasureDepthRealism: expected a non-empty CV_16UC1 depth image (mm)");
  DepthRealismStats s;
  const int w = depth_mm.cols, h = depth_mm.rows;
  s.pixels = static_cast<int64_t>(w) * h;
  double lo_edge = kDiscontinuityMm;
  for (const double hi_edge : kJumpEdgesMm) {
    s.flying_by_jump.push_back({lo_edge, hi_edge, 0, 0, 0});
    lo_edge = hi_edge;
  }
  for (int y = 0; y < h; ++y) {
    const uint16_t* row = depth_mm.ptr<uint16_t>(y);
    for (int x = 0; x < w; ++x) {
      const int d = row[x];
      if (d == 0) {
        ++s.invalid;
        continue;
      }
      int lo = d, hi = d;
      for (int dy = -1; dy <= 1; ++dy) {
        if (y + dy < 0 || y + dy >= h) continue;
        const uint16_t* r = depth_mm.ptr<uint16_t>(y + dy);
        for (int dx = -1; dx <= 1; ++dx) {
          if (x + dx < 0 || x + dx >= w) continue;
          const int n = r[x + dx];
          if (n == 0) continue;
          lo = std::min(lo, n);
          hi = std::max(hi, n);
        }
      }
      if (hi - lo <= kDiscontinuityMm) continue;
      ++s.discontinuity;
      const bool flying = d - lo > kFlyingMm && hi - d > kFlyingMm;
      if (flying) ++s.flying;
      for (FlyingBin& b : s.flying_by_jump)
        if (hi - lo <= b.hi_mm) {
          ++b.discontinuity;
          if (flying) ++b.flying;
          break;
        }
    }
  }
  for (FlyingBin& b : s.flying_by_jump)
    b.share = b.discontinuity > 0 ? static_cast<double>(b.flying) / b.discontinuity : 0;
  // Step pixels.
  int64_t invalid = 0, near = 0, far = 0, between = 0;
  for (int y = 1; y + 1 < h; ++y)
    for (int x = 1; x + 1 < w; ++x)
      for (const auto [dx, dy] : {std::pair{1, 0}, std::pair{0, 1}}) {
        const int a = depth_mm.at<uint16_t>(y - dy, x - dx), b = depth_mm.at<uint16_t>(y + dy, x + dx);
        if (a == 0 || b == 0 || std::abs(a - b) <= kStepMm) continue;
        const int d = depth_mm.at<uint16_t>(y, x);
        const int lo = std::min(a, b), hi = std::max(a, b);
        if (d == 0)
          ++invalid;
        else if (std::abs(d - lo) <= kFlyingMm)
          ++near;
        else if (std::abs(d - hi) <= kFlyingMm)
          ++far;
        else
          ++between;
      }
  s.step_pixels = invalid + near + far + between;
  if (s.step_pixels > 0) {
    const double n = static_cast<double>(s.step_pixels);
    s.step_invalid = invalid / n;
    s.step_near = near / n;
    s.step_far = far / n;
    s.step_between = between / n;
  }
  s.invalid_share = s.pixels > 0 ? static_cast<double>(s.invalid) / s.pixels : 0;
  s.flying_share = s.discontinuity > 0 ? static_cast<double>(s.flying) / s.discontinuity : 0;

  // Plane sigma on the 9x9 grid. The design matrix is the same for every
  // block (x, y relative to the block), so its pseudo-inverse is computed once.
  Eigen::Matrix<double, kBlock * kBlock, 3> a;
  for (int j = 0; j < kBlock; ++j)
    for (int i = 0; i < kBlock; ++i) a.row(j * kBlock + i) << i - 4.0, j - 4.0, 1.0;
  const Eigen::Matrix<double, 3, kBlock * kBlock> pinv =
      (a.transpose() * a).inverse() * a.transpose();
  const int nbins = static_cast<int>(std::lround((kLastBinMm - kFirstBinMm) / kBinMm));
  std::vector<std::vector<double>> sigmas(nbins);
  Eigen::Matrix<double, kBlock * kBlock, 1> z;
  for (int by = 0; by + kBlock <= h; by += kBlock)
    for (int bx = 0; bx + kBlock <= w; bx += kBlock) {
      bool all_valid = true;
      for (int j = 0; j < kBlock && all_valid; ++j) {
        const uint16_t* r = depth_mm.ptr<uint16_t>(by + j);
        for (int i = 0; i < kBlock; ++i) {
          if (r[bx + i] == 0) {
            all_valid = false;
            break;
          }
          z(j * kBlock + i) = r[bx + i];
        }
      }
      if (!all_valid) continue;
      const Eigen::Vector3d coef = pinv * z;
      const Eigen::Matrix<double, kBlock * kBlock, 1> res = z - a * coef;
      if (res.cwiseAbs().maxCoeff() >= kMaxResidualMm) continue;
      const double mean = z.mean();
      const int bin = static_cast<int>(std::floor((mean - kFirstBinMm) / kBinMm));
      if (bin < 0 || bin >= nbins) continue;
      sigmas[bin].push_back(std::sqrt(res.squaredNorm() / (kBlock * kBlock - 3)));
    }
  for (int b = 0; b < nbins; ++b) {
    PlaneSigmaBin bin;
    bin.lo_mm = kFirstBinMm + b * kBinMm;
    bin.hi_mm = bin.lo_mm + kBinMm;
    bin.blocks = static_cast<int>(sigmas[b].size());
    bin.median_sigma_mm = Median(sigmas[b]);
    s.plane_sigma.push_back(bin);
  }
  return s;
}

double StepRise(const std::vector<double>& profile, double spacing) {
  const int n = static_cast<int>(profile.size());
  if (n < 10) return -1;
  const int end = std::max(1, n / 5);
  double first = 0, last = 0;
  for (int i = 0; i < end; ++i) {
    first += profile[i];
    last += profile[n - 1 - i];
  }
  first /= end;
  last /= end;
  if (std::abs(last - first) < 10.0) return -1;
  // Normalised so that it rises from 0 to 1.
  std::vector<double> p(n);
  for (int i = 0; i < n; ++i) p[i] = (profile[i] - first) / (last - first);
  auto crossing = [&](int i, double level) {  // between i - 1 and i
    const double a = p[i - 1], b = p[i];
    return (i - 1) + (b != a ? (level - a) / (b - a) : 0.5);
  };
  int i90 = -1;
  for (int i = 1; i < n; ++i)
    if (p[i - 1] < 0.9 && p[i] >= 0.9) {
      i90 = i;
      break;
    }
  if (i90 < 0) return -1;
  int i10 = -1;
  for (int i = i90; i >= 1; --i)
    if (p[i - 1] < 0.1 && p[i] >= 0.1) {
      i10 = i;
      break;
    }
  if (i10 < 0) return -1;
  return (crossing(i90, 0.9) - crossing(i10, 0.1)) * spacing;
}

EdgeRiseStats MeasureEdgeRise(const cv::Mat& image, int inner_cols, int inner_rows) {
  HAIRLAB_CHECK(!image.empty() && (image.type() == CV_8UC3 || image.type() == CV_8UC1),
                "MeasureEdgeRise: expected an 8-bit BGR or grey image");
  HAIRLAB_CHECK(inner_cols >= 2 && inner_rows >= 2, "MeasureEdgeRise: the board needs at least ",
                "2 x 2 inner corners, got ", inner_cols, " x ", inner_rows);
  EdgeRiseStats out;
  cv::Mat grey;
  if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else
    grey = image;
  std::vector<cv::Point2f> corners;
  const cv::Size pattern(inner_cols, inner_rows);
  if (!cv::findChessboardCorners(grey, pattern, corners,
                                 cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE))
    return out;
  cv::cornerSubPix(grey, corners, cv::Size(5, 5), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.01));
  out.found = true;
  cv::Mat f;
  grey.convertTo(f, CV_32FC1);
  std::vector<double> rises, sides;
  constexpr double kStep = 0.1;  // profile sampling, pixels
  auto edge = [&](const cv::Point2f& p, const cv::Point2f& q) {
    const Eigen::Vector2d a(p.x, p.y), b(q.x, q.y);
    const double side = (b - a).norm();
    sides.push_back(side);
    const Eigen::Vector2d mid = 0.5 * (a + b);
    const Eigen::Vector2d normal = Eigen::Vector2d(-(b - a).y(), (b - a).x()) / side;
    // Across the edge to 0.35 of a square on each side: clear of the corners'
    // neighbouring edges, on both squares' plateau.
    const double reach = 0.35 * side;
    std::vector<double> profile;
    for (double t = -reach; t <= reach; t += kStep) {
      double v;
      const Eigen::Vector2d s = mid + t * normal;
      if (!Sample(f, s.x(), s.y(), &v)) return;
      profile.push_back(v);
    }
    const double rise = StepRise(profile, kStep);
    if (rise > 0) rises.push_back(rise);
  };
  for (int r = 0; r < inner_rows; ++r)
    for (int c = 0; c < inner_cols; ++c) {
      const cv::Point2f& p = corners[r * inner_cols + c];
      if (c + 1 < inner_cols) edge(p, corners[r * inner_cols + c + 1]);
      if (r + 1 < inner_rows) edge(p, corners[(r + 1) * inner_cols + c]);
    }
  out.edges = static_cast<int>(rises.size());
  out.median_rise_px = Median(rises);
  out.square_px = Median(sides);
  return out;
}

std::vector<int> NearFrontal(const std::vector<EdgeRiseStats>& views) {
  double largest = 0;
  for (const auto& v : views)
    if (v.found) largest = std::max(largest, v.square_px);
  std::vector<int> out;
  for (int i = 0; i < static_cast<int>(views.size()); ++i)
    if (views[i].found && views[i].edges > 0 && views[i].square_px >= 0.9 * largest)
      out.push_back(i);
  return out;
}

std::string FormatDepthRealism(const DepthRealismStats& s) {
  std::string out = StrCat("invalid ", Fixed(100.0 * s.invalid_share, 1), " %  flying ",
                           Fixed(s.flying_share, 3), " (", s.flying, "/", s.discontinuity,
                           ")  plane sigma mm:");
  for (const auto& b : s.plane_sigma) {
    if (b.blocks == 0) continue;
    out += StrCat(" ", Fixed(b.lo_mm / 1000, 1), "-", Fixed(b.hi_mm / 1000, 1), "m ",
                  Fixed(b.median_sigma_mm, 2), " (", b.blocks, ")");
  }
  return out;
}

std::string FormatFlyingByJump(const DepthRealismStats& s) {
  std::string out = "flying by jump mm:";
  for (const FlyingBin& b : s.flying_by_jump) {
    if (b.discontinuity == 0) continue;
    out += StrCat(" ", Fixed(b.lo_mm, 0), b.hi_mm < 1e8 ? StrCat("-", Fixed(b.hi_mm, 0)) : "+",
                  " ", Fixed(b.share, 2), " (", b.discontinuity, ")");
  }
  out += StrCat("  steps > ", kStepMm, " mm: ", s.step_pixels, ", invalid ", Fixed(s.step_invalid, 2),
                " near ", Fixed(s.step_near, 2), " far ", Fixed(s.step_far, 2), " between ",
                Fixed(s.step_between, 2));
  return out;
}

}  // namespace hairlab
