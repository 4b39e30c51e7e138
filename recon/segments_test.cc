#include "recon/segments.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace hairlab {
namespace {

std::vector<Eigen::Vector2f> Line(Eigen::Vector2f a, Eigen::Vector2f b, int n) {
  std::vector<Eigen::Vector2f> l;
  for (int i = 0; i <= n; ++i) l.push_back(a + (b - a) * (float(i) / n));
  return l;
}

TEST(Segments, TenControlPointsAtEqualArcLengthOnALine) {
  SegmentOptions o;
  const auto cp = FitControlPoints(Line({10, 20}, {10, 110}, 90), o);
  for (int k = 0; k < kControlPointsPerSegment; ++k) {
    EXPECT_NEAR(cp[k].x(), 10.f, 1e-3);
    EXPECT_NEAR(cp[k].y(), 20.f + 10.f * k, 1e-2);
  }
}

TEST(Segments, SplineFollowsAnArcAndSmoothsPixelSteps) {
  // A quarter circle of radius 60 sampled at integer pixels.
  std::vector<Eigen::Vector2f> l;
  for (int i = 0; i <= 94; ++i) {
    const double t = 1.5707963 * i / 94;
    l.emplace_back(std::round(100 + 60 * std::cos(t)), std::round(100 + 60 * std::sin(t)));
  }
  SegmentOptions o;
  const auto cp = FitControlPoints(l, o);
  for (const auto& p : cp) EXPECT_NEAR((p - Eigen::Vector2f(100, 100)).norm(), 60.f, 0.8f);
  EXPECT_LT((cp.front() - Eigen::Vector2f(160, 100)).norm(), 1.0f);
  EXPECT_LT((cp.back() - Eigen::Vector2f(100, 160)).norm(), 1.0f);
}

TEST(Segments, HeadRules) {
  cv::Mat mask = cv::Mat::zeros(200, 200, CV_8U);
  cv::rectangle(mask, {60, 40}, {140, 190}, 255, -1);
  SegmentOptions o;
  const Eigen::Vector2f crown = CrownPoint(mask, o);
  EXPECT_NEAR(crown.x(), 100.f, 0.5f);
  EXPECT_NEAR(crown.y(), 40.f, 1e-3);
  // Drawn bottom-up: the head (closer to the crown) is the upper end.
  const auto up = Line({100, 150}, {100, 60}, 90);
  EXPECT_TRUE(HeadIsLast(up, crown, o));
  const auto down = Line({100, 60}, {100, 150}, 90);
  EXPECT_FALSE(HeadIsLast(down, crown, o));
  auto segs = MakeSegments({Line({70, 170}, {90, 80}, 90)}, mask, o);
  ASSERT_EQ(segs.size(), 1u);
  EXPECT_NEAR(segs[0].control_points[0].y(), 80.f, 0.5f);  // head up
  EXPECT_NEAR(segs[0].control_points[9].y(), 170.f, 0.5f);
  // A horizontal segment: the end nearer the crown's x is the head.
  segs = MakeSegments({Line({20, 100}, {95, 100}, 75)}, mask, o);
  EXPECT_NEAR(segs[0].control_points[0].x(), 95.f, 0.5f);
  o.head_rule = "image_up";
  segs = MakeSegments({Line({20, 100}, {95, 90}, 75)}, mask, o);
  EXPECT_NEAR(segs[0].control_points[0].y(), 90.f, 0.5f);
  o.head_rule = "none";
  segs = MakeSegments({Line({20, 100}, {95, 90}, 75)}, mask, o);
  EXPECT_NEAR(segs[0].control_points[0].x(), 20.f, 0.5f);
  o.head_rule = "root";
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace hairlab
