#include "recon/trace.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "core/error.h"
#include "core/math.h"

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
    pts.emplace_back(static_cast<int>(std::lround(x + s * nx)),
                     static_cast<int>(std::lround(y + s * ny)));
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
  struct C {
    cv::Point a, b;
    double bulge;
  };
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
    TraceResult r = TraceRidges({.ridges = drawn}, o);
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
  cv::line(img, {20, 100}, {180, 100}, 255);  // horizontal
  cv::line(img, {100, 20}, {100, 180}, 255);  // vertical: an X with the first
  cv::circle(img, {20, 20}, 0, 255, -1);      // isolated pixel
  cv::line(img, {150, 20}, {158, 20}, 255);   // short: 8 px
  TraceOptions o;
  TraceResult r = TraceRidges({.ridges = img}, o);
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
  TraceResult m = TraceRidges({.ridges = img, .mask = mask}, o);
  ASSERT_EQ(m.polylines.size(), 1u);
  for (const auto& p : m.polylines[0]) EXPECT_LT(p.x(), 90 - o.mask_erode_px);
}

TEST(Trace, TracedLineLeavingTheFieldIsCutAtTheKink) {
  // A drawn ridge: vertical from (50, 20) to (50, 80), then at 45 deg to (90, 120).
  cv::Mat img = cv::Mat::zeros(140, 140, CV_8U);
  cv::line(img, {50, 20}, {50, 80}, 255, 1);
  cv::line(img, {50, 80}, {90, 120}, 255, 1);
  const TraceResult t = TraceRidges({.ridges = img}, TraceOptions());
  ASSERT_EQ(t.polylines.size(), 1u);
  // A vertical field: the diagonal is 45 deg off and goes; the vertical run
  // stays up to half a tangent chord (3 px) before the kink.
  cv::Mat vertical(img.size(), CV_32F, cv::Scalar(static_cast<float>(M_PI / 2)));
  TraceOptions o;
  o.max_field_deviation_deg = 20;
  o.field_cut_at_peak = false;  // the whole disagreeing run goes
  CutLines cut = CutAtField(t.polylines, vertical, o);
  auto pieces = cut.lines;
  ASSERT_EQ(pieces.size(), 1u);
  EXPECT_LT(EndError(pieces[0], {50, 20}, {50, 80}), 4.0);
  EXPECT_NEAR(cut.removed_px, 40 * std::sqrt(2.0), 6.0);
  // The field turning to 45 deg right of x = 52 (the kink's side): both runs
  // agree with it and stay, as two pieces cut at the kink (within 3 px of
  // arc, 3 diagonal pixels = 4.2 px on the diagonal side).
  cv::Mat turning = vertical.clone();
  turning.colRange(53, 140).setTo(static_cast<float>(M_PI / 4));
  pieces = CutAtField(t.polylines, turning, o).lines;
  ASSERT_EQ(pieces.size(), 2u);
  std::sort(pieces.begin(), pieces.end(),
            [](const auto& a, const auto& b) {
              return a.front().x() + a.back().x() < b.front().x() + b.back().x();
            });
  EXPECT_LT(EndError(pieces[0], {50, 20}, {50, 80}), 4.0);
  EXPECT_LT(EndError(pieces[1], {50, 80}, {90, 120}), 4.5);
  // Off: the traced line comes back whole.
  o.max_field_deviation_deg = 0;
  pieces = CutAtField(t.polylines, vertical, o).lines;
  ASSERT_EQ(pieces.size(), 1u);
  EXPECT_EQ(pieces[0].size(), t.polylines[0].size());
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

// A vertical line from (40, 20) to (40, 50), then `jog` px sideways along a
// diagonal, then vertical again down to y = 90.
std::vector<Eigen::Vector2f> JoggedLine(int jog) {
  std::vector<Eigen::Vector2f> line;
  for (int y = 20; y <= 50; ++y) line.emplace_back(40, y);
  for (int k = 1; k <= jog; ++k) line.emplace_back(40 + k, 50 + k);
  for (int y = 51 + jog; y <= 90; ++y) line.emplace_back(40 + jog, y);
  return line;
}

TEST(Trace, FieldCutIgnoresShortDisagreementWhenItMustBeSustained) {
  cv::Mat vertical(120, 100, CV_32F, cv::Scalar(static_cast<float>(M_PI / 2)));
  // A 2 px diagonal jog: 6 px chords across it turn by up to ~18-34 deg for a
  // few points only (a skeleton's staircase, a junction's stub).
  const auto line = JoggedLine(2);
  FieldCut c;
  c.max_deviation_deg = 15;
  c.min_length_px = 10;
  auto pieces = SplitAtFieldDisagreement({line}, vertical, c).lines;
  ASSERT_EQ(pieces.size(), 2u);  // every disagreeing point cuts
  c.min_run_px = 10;             // the run is about 5 px of arc: kept
  pieces = SplitAtFieldDisagreement({line}, vertical, c).lines;
  ASSERT_EQ(pieces.size(), 1u);
  EXPECT_EQ(pieces[0].size(), line.size());
  // A 20 px diagonal is sustained: cut.
  pieces = SplitAtFieldDisagreement({JoggedLine(20)}, vertical, c).lines;
  EXPECT_EQ(pieces.size(), 2u);
}

TEST(Trace, FieldCutAtPeakKeepsTheDisagreeingStretch) {
  // Vertical from y = 20 to 50, a horizontal stretch of 20 px, vertical again
  // to y = 90, under a vertical field (as in streamlines_test.cc).
  std::vector<Eigen::Vector2f> line;
  for (int y = 20; y <= 50; ++y) line.emplace_back(40, y);
  for (int x = 41; x <= 60; ++x) line.emplace_back(x, 50);
  for (int y = 51; y <= 90; ++y) line.emplace_back(60, y);
  cv::Mat vertical(120, 100, CV_32F, cv::Scalar(static_cast<float>(M_PI / 2)));
  FieldCut c;
  c.max_deviation_deg = 20;
  c.min_length_px = 10;
  c.cut_at_peak = true;
  c.cut_gap_px = 4;
  const CutLines cut = SplitAtFieldDisagreement({line}, vertical, c);
  const auto& pieces = cut.lines;
  // One cut where the line has turned fully away from the field: the first
  // point whose 6 px chord is horizontal, (43, 50); the points within 2 px of
  // arc of it, x = 41..45, go (5 px counted); the rest of the stretch stays.
  ASSERT_EQ(pieces.size(), 2u);
  EXPECT_EQ(pieces[0].front(), Eigen::Vector2f(40, 20));
  EXPECT_EQ(pieces[0].back(), Eigen::Vector2f(40, 50));
  EXPECT_EQ(pieces[1].front(), Eigen::Vector2f(46, 50));
  EXPECT_EQ(pieces[1].back(), Eigen::Vector2f(60, 90));
  EXPECT_NEAR(cut.removed_px, 5.0, 0.01);
  // Through TraceOptions (CutAtField) the same.
  TraceOptions o;
  o.max_field_deviation_deg = 20;
  o.field_cut_at_peak = true;
  o.min_length_px = 10;
  EXPECT_EQ(CutAtField({line}, vertical, o).lines.size(), 2u);
}

TEST(Trace, KinkCutSplitsACornerButNotASmoothBend) {
  // A corner of 40 deg at (50, 80): vertical down, then 40 deg off vertical.
  std::vector<Eigen::Vector2f> corner;
  for (int y = 20; y <= 80; ++y) corner.emplace_back(50, y);
  const double a = Radians(40);
  for (int k = 1; k <= 40; ++k)
    corner.emplace_back(std::round(50 + k * std::sin(a)), std::round(80 + k * std::cos(a)));
  TraceOptions o;
  o.max_kink_deg = 25;
  o.min_length_px = 10;
  const CutLines cut = CutAtKinks({corner}, o);
  auto pieces = cut.lines;
  ASSERT_EQ(pieces.size(), 2u);
  EXPECT_EQ(cut.cuts, 1);
  // The cut is at the corner (within the 4 px gap and a pixel).
  EXPECT_LT((pieces[0].back() - Eigen::Vector2f(50, 80)).norm(), 3.5);
  EXPECT_LT((pieces[1].front() - Eigen::Vector2f(50, 80)).norm(), 3.5);
  // A quarter circle of radius 60 px turns its 6 px chords by ~6 deg: whole.
  std::vector<Eigen::Vector2f> arc;
  for (int k = 0; k <= 94; ++k) {
    const double t = k / 60.0;
    const Eigen::Vector2f p(std::round(100 + 60 * std::cos(t)), std::round(100 + 60 * std::sin(t)));
    if (arc.empty() || (arc.back() - p).norm() > 0) arc.push_back(p);
  }
  pieces = CutAtKinks({arc}, o).lines;
  ASSERT_EQ(pieces.size(), 1u);
  EXPECT_EQ(pieces[0].size(), arc.size());
  // Off: unchanged.
  o.max_kink_deg = 0;
  EXPECT_EQ(CutAtKinks({corner}, o).lines.size(), 1u);
}

TEST(Trace, OptionsAreChecked) {
  TraceOptions o;
  o.thinning = "medial_axis";
  EXPECT_THROW(o.Check(), Error);
  o = TraceOptions();
  o.field_min_run_px = -1;
  EXPECT_THROW(o.Check(), Error);
  o = TraceOptions();
  o.max_kink_deg = 200;
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace hairlab
