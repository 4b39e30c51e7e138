#include "recon/trace.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace hairlab {
namespace {

std::vector<cv::Point> Curve(cv::Point a, cv::Point b, double bulge) {
  std::vector<cv::Point> pts;
  const int n = 40;
  for (int i = 0; i <= n; ++i) {
    const double t = double(i) / n;
    const double x = a.x + t * (b.x - a.x), y = a.y + t * (b.y - a.y);
    // Bulge sideways (perpendicular to a->b).
    const double len = std::hypot(b.x - a.x, b.y - a.y);
    const double nx = -(b.y - a.y) / len, ny = (b.x - a.x) / len;
    const double s = bulge * std::sin(3.14159265 * t);
    pts.emplace_back(static_cast<int>(std::lround(x + s * nx)), static_cast<int>(std::lround(y + s * ny)));
  }
  return pts;
}

double EndError(const std::vector<Eigen::Vector2f>& line, cv::Point a, cv::Point b) {
  const Eigen::Vector2f A(a.x, a.y), B(b.x, b.y);
  const double direct = std::max((line.front() - A).norm(), (line.back() - B).norm());
  const double swapped = std::max((line.front() - B).norm(), (line.back() - A).norm());
  return std::min(direct, swapped);
}

TEST(Trace, DrawnCurvesGiveTheirNumberAndEndpoints) {
  cv::Mat img = cv::Mat::zeros(300, 400, CV_8U);
  struct C { cv::Point a, b; double bulge; };
  const std::vector<C> curves = {{{30, 20}, {60, 260}, 15},
                                 {{120, 40}, {110, 280}, -20},
                                 {{200, 30}, {330, 250}, 25},
                                 {{250, 20}, {380, 60}, 5},
                                 {{160, 200}, {250, 290}, 0}};
  for (const auto& c : curves) {
    const auto pts = Curve(c.a, c.b, c.bulge);
    cv::polylines(img, pts, false, 255, 1, cv::LINE_8);
  }
  for (int thickness : {1, 3}) {
    cv::Mat drawn = img.clone();
    if (thickness > 1) cv::dilate(img, drawn, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
    TraceOptions o;
    TraceResult r = TraceRidges(drawn, cv::Mat(), o);
    ASSERT_EQ(r.polylines.size(), curves.size()) << "thickness " << thickness;
    for (const auto& c : curves) {
      double best = 1e9;
      for (const auto& l : r.polylines) best = std::min(best, EndError(l, c.a, c.b));
      EXPECT_LT(best, 2.0) << "curve from " << c.a << " to " << c.b << ", thickness " << thickness;
    }
  }
}

TEST(Trace, JunctionsSplitIsolatedAndShortDropMaskApplies) {
  cv::Mat img = cv::Mat::zeros(200, 200, CV_8U);
  cv::line(img, {20, 100}, {180, 100}, 255);   // horizontal
  cv::line(img, {100, 20}, {100, 180}, 255);   // vertical: an X with the first
  cv::circle(img, {20, 20}, 0, 255, -1);       // isolated pixel
  cv::line(img, {150, 20}, {158, 20}, 255);    // short: 8 px
  TraceOptions o;
  TraceResult r = TraceRidges(img, cv::Mat(), o);
  EXPECT_GE(r.junctions, 1);
  EXPECT_EQ(r.polylines.size(), 4u);  // four arms of the X
  EXPECT_EQ(r.isolated, 1);
  EXPECT_GE(r.dropped_short, 1);
  for (const auto& l : r.polylines) {
    const Eigen::Vector2f c(100, 100);
    const double near = std::min((l.front() - c).norm(), (l.back() - c).norm());
    EXPECT_LT(near, 4.0);
    EXPECT_GT(near, 0.5);
  }
  // A mask keeps only what lies inside (eroded by mask_erode_px).
  cv::Mat mask = cv::Mat::zeros(200, 200, CV_8U);
  mask(cv::Rect(0, 0, 90, 200)).setTo(255);
  TraceResult m = TraceRidges(img, mask, o);
  ASSERT_EQ(m.polylines.size(), 1u);
  for (const auto& p : m.polylines[0]) EXPECT_LT(p.x(), 90 - o.mask_erode_px);
}

TEST(Trace, CrossingNumber) {
  cv::Mat b = cv::Mat::zeros(5, 5, CV_8U);
  b.at<uchar>(2, 2) = 1;
  EXPECT_EQ(CrossingNumber(b, 2, 2), 0);
  b.at<uchar>(1, 2) = 1;
  EXPECT_EQ(CrossingNumber(b, 2, 2), 1);
  b.at<uchar>(3, 2) = 1;
  EXPECT_EQ(CrossingNumber(b, 2, 2), 2);
  b.at<uchar>(2, 3) = 1;
  EXPECT_EQ(CrossingNumber(b, 2, 2), 3);
}

TEST(Trace, OptionsAreChecked) {
  TraceOptions o;
  o.thinning = "medial_axis";
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace hairlab
