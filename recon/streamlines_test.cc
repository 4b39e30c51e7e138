#include "recon/streamlines.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/error.h"

namespace hairlab {
namespace {

// A vertical field (theta = 90 deg: image x toward y) on a 60 x 100 rectangle.
cv::Mat VerticalField(cv::Mat* mask) {
  cv::Mat theta(120, 100, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  *mask = cv::Mat::zeros(theta.size(), CV_8U);
  const cv::Rect box(20, 10, 60, 100);
  theta(box).setTo(static_cast<float>(M_PI / 2));
  (*mask)(box).setTo(255);
  return theta;
}

TEST(Streamlines, AVerticalFieldGivesEvenlySpacedVerticalLines) {
  cv::Mat mask;
  const cv::Mat theta = VerticalField(&mask);
  StreamlineOptions o;  // eroded by 2 px: x in [22, 77]
  o.separation_px = 3;
  const auto lines = TraceStreamlines({.orientation = theta, .mask = mask}, {}, o);
  // Seeds every 3 px from x = 0 inside the eroded box: x = 24, 27, ..., 75.
  ASSERT_EQ(lines.size(), 18u);
  std::vector<float> xs;
  for (const auto& l : lines) {
    for (const auto& p : l) EXPECT_NEAR(p.x(), l[0].x(), 1e-4);
    // Each spans the eroded box's height (y in [12, 107]); the sense is the
    // seed's (an orientation has none; lifting orients roots up).
    EXPECT_NEAR(std::abs(l.back().y() - l.front().y()), 95.0, 1e-3);
    xs.push_back(l[0].x());
  }
  std::sort(xs.begin(), xs.end());
  for (size_t i = 1; i < xs.size(); ++i) EXPECT_NEAR(xs[i] - xs[i - 1], 3.0, 1e-4);
}

TEST(Streamlines, KeepTheirDistanceFromGivenLines) {
  cv::Mat mask;
  const cv::Mat theta = VerticalField(&mask);
  StreamlineOptions o;
  o.separation_px = 6;
  // A traced line at x = 50 over the whole height.
  const std::vector<std::vector<Eigen::Vector2f>> given{{{50, 12}, {50, 107}}};
  const auto lines = TraceStreamlines({.orientation = theta, .mask = mask}, given, o);
  ASSERT_FALSE(lines.empty());
  for (const auto& l : lines)
    for (const auto& p : l) EXPECT_GE(std::abs(p.x() - 50.0f), 6.0f);
}

TEST(Streamlines, FollowACircularField) {
  // Orientation tangent to circles around (100, 100), on a ring 40..80 px.
  cv::Mat theta(200, 200, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  cv::Mat mask = cv::Mat::zeros(theta.size(), CV_8U);
  for (int y = 0; y < 200; ++y)
    for (int x = 0; x < 200; ++x) {
      const double dx = x - 100, dy = y - 100, r = std::hypot(dx, dy);
      if (r < 40 || r > 80) continue;
      double a = std::atan2(dy, dx) + M_PI / 2;
      a = std::fmod(a + 2 * M_PI, M_PI);
      theta.at<float>(y, x) = static_cast<float>(a);
      mask.at<uchar>(y, x) = 255;
    }
  StreamlineOptions o;
  o.separation_px = 8;
  const auto lines = TraceStreamlines({.orientation = theta, .mask = mask}, {}, o);
  ASSERT_GE(lines.size(), 3u);
  for (const auto& l : lines) {
    const double r0 = (l[0] - Eigen::Vector2f(100, 100)).norm();
    // RK2 at 1 px keeps the radius (the drift of a midpoint step is
    // O(h^3 / r^2) per step).
    for (const auto& p : l) EXPECT_NEAR((p - Eigen::Vector2f(100, 100)).norm(), r0, 0.5);
  }
  // A line stops where it comes back onto itself, so the first (seeded at
  // the ring's top, traced both ways) closes its circle once: between 0.9 and
  // 1 turn of 2 pi r, not the 2000 px of max_length_px.
  const double r0 = (lines[0][0] - Eigen::Vector2f(100, 100)).norm();
  const double len = static_cast<double>(lines[0].size() - 1) * o.step_px;
  EXPECT_GT(len, 0.9 * 2 * M_PI * r0);
  EXPECT_LT(len, 2 * M_PI * r0);
}

TEST(Streamlines, FieldDisagreementCutsATracedLine) {
  cv::Mat mask;
  const cv::Mat theta = VerticalField(&mask);
  // Vertical from y = 20 to 50, a horizontal stretch of 20 px, vertical again to y = 90.
  std::vector<Eigen::Vector2f> line;
  for (int y = 20; y <= 50; ++y) line.emplace_back(40, y);
  for (int x = 41; x <= 60; ++x) line.emplace_back(x, 50);
  for (int y = 51; y <= 90; ++y) line.emplace_back(60, y);
  const FieldCut cut{.max_deviation_deg = 20.0, .tangent_px = 6.0, .min_length_px = 15.0};
  const CutLines kept = SplitAtFieldDisagreement({line}, theta, cut);
  const auto& pieces = kept.lines;
  ASSERT_EQ(pieces.size(), 2u);
  // The vertical runs survive except within half a chord (3 px) of the corners.
  EXPECT_EQ(pieces[0].front(), Eigen::Vector2f(40, 20));
  EXPECT_NEAR(pieces[0].back().y(), 47.0f, 1.01f);
  EXPECT_NEAR(pieces[1].front().y(), 53.0f, 1.01f);
  EXPECT_EQ(pieces[1].back(), Eigen::Vector2f(60, 90));
  EXPECT_NEAR(kept.removed_px, 20 + 2 * 3, 3.0);
  // Off (0 deg): the line comes back whole.
  const auto same = SplitAtFieldDisagreement({line}, theta, FieldCut{.max_deviation_deg = 0}).lines;
  ASSERT_EQ(same.size(), 1u);
  EXPECT_EQ(same[0].size(), line.size());
}

TEST(Streamlines, OptionsAreChecked) {
  StreamlineOptions o;
  o.separation_px = 0;
  EXPECT_THROW(o.Check(), Error);
  o = StreamlineOptions();
  o.max_field_deviation_deg = 120;
  EXPECT_THROW(o.Check(), Error);
}

TEST(Streamlines, TheStageCutsTheStrandsThenAddsStreamlinesWithFreshIds) {
  cv::Mat mask;
  const cv::Mat theta = VerticalField(&mask);
  // One traced strand: vertical, a 20 px horizontal stretch, vertical again.
  Strands2D strands;
  strands.sensor = "kinect0";
  strands.image_width = theta.cols;
  strands.image_height = theta.rows;
  Strand2D s;
  s.id = 7;
  s.segment_ids = {3, 4};
  for (int y = 20; y <= 50; ++y) s.polyline.emplace_back(40, y);
  for (int x = 41; x <= 60; ++x) s.polyline.emplace_back(x, 50);
  for (int y = 51; y <= 90; ++y) s.polyline.emplace_back(60, y);
  strands.strands.push_back(s);
  StreamlineOptions o;
  o.separation_px = 6;
  StreamlineSummary sum;
  const Strands2D out =
      ComputeStreamlines({.orientation = theta, .mask = mask, .strands = &strands}, o, &sum);
  EXPECT_EQ(out.sensor, "kinect0");
  EXPECT_EQ(out.image_width, theta.cols);
  EXPECT_TRUE(out.segments.empty());
  EXPECT_EQ(sum.strands_in, 1);
  EXPECT_EQ(sum.pieces, 2);
  EXPECT_NEAR(sum.cut_px, 26, 3.0);
  EXPECT_GT(sum.lines, 0);
  ASSERT_EQ(out.strands.size(), static_cast<size_t>(sum.pieces + sum.lines));
  for (size_t i = 0; i < out.strands.size(); ++i) {
    EXPECT_EQ(out.strands[i].id, static_cast<int>(i));
    EXPECT_TRUE(out.strands[i].segment_ids.empty());
  }
  EXPECT_EQ(out.strands[0].polyline.front(), Eigen::Vector2f(40, 20));
  EXPECT_EQ(sum.ToJson()["lines"], sum.lines);
  // Off: the strands come back unchanged.
  o.enabled = false;
  StreamlineSummary off;
  const Strands2D same =
      ComputeStreamlines({.orientation = theta, .mask = mask, .strands = &strands}, o, &off);
  ASSERT_EQ(same.strands.size(), 1u);
  EXPECT_EQ(same.strands[0].polyline, s.polyline);
  EXPECT_FALSE(off.enabled);
  EXPECT_EQ(off.BriefReport(), "streamlines: off");
}

}  // namespace
}  // namespace hairlab
