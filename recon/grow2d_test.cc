#include "recon/grow2d.h"

#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include "core/error.h"

namespace hairlab {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A pixel polyline along p(t) = a + t * dir for t in [t0, t1], rounded to pixels.
std::vector<Eigen::Vector2f> Piece(Eigen::Vector2f a, double angle, double t0, double t1,
                                   double wave = 0) {
  std::vector<Eigen::Vector2f> l;
  const Eigen::Vector2f d(std::cos(angle), std::sin(angle)), n(-d.y(), d.x());
  for (double t = t0; t <= t1 + 1e-9; t += 1.0) {
    const Eigen::Vector2f p = a + float(t) * d + float(wave * std::sin(t / 40.0)) * n;
    l.emplace_back(std::round(p.x()), std::round(p.y()));
  }
  return l;
}

std::vector<Segment2D> Segs(const std::vector<std::vector<Eigen::Vector2f>>& lines, const cv::Mat& mask) {
  return MakeSegments(lines, mask, SegmentOptions());
}

TEST(Grow2D, BrokenLinesAreReconnectedInOrder) {
  cv::Mat mask = cv::Mat::zeros(400, 300, CV_8U);
  mask(cv::Rect(20, 10, 260, 380)).setTo(255);
  std::vector<std::vector<Eigen::Vector2f>> lines;
  // Five roughly vertical strands 9 px apart, each broken into 4 pieces with
  // gaps of 5 to 12 px; pieces listed in shuffled order.
  std::vector<std::vector<int>> truth;
  for (int s = 0; s < 5; ++s) {
    const Eigen::Vector2f a(100 + 9 * s, 30);
    const double ang = kPi / 2 + 0.05;
    std::vector<std::pair<double, double>> spans = {{0, 60}, {66 + s, 140}, {148, 220 - s}, {232 - s, 320}};
    truth.emplace_back();
    for (const auto& [t0, t1] : spans) {
      truth.back().push_back(static_cast<int>(lines.size()));
      lines.push_back(Piece(a, ang, t0, t1, 3.0));
    }
  }
  auto segs = Segs(lines, mask);
  Grow2DOptions o;
  Grow2DSummary sum;
  auto strands = GrowAndConnect(&segs, {.mask = mask}, o, SegmentOptions(), &sum);
  ASSERT_EQ(strands.size(), 5u);
  std::set<std::vector<int>> got;
  for (const auto& s : strands) got.insert(s.segment_ids);
  for (const auto& t : truth) EXPECT_TRUE(got.count(t)) << "strand from segment " << t[0];
  // Heads are up (the crown is at the top), and each segment runs head to tail.
  for (const auto& s : strands) {
    for (int id : s.segment_ids) EXPECT_LT(segs[id].control_points[0].y(), segs[id].control_points[9].y());
    EXPECT_LT(s.polyline.front().y(), s.polyline.back().y());
  }
  Strands2D all;
  all.strands = strands;
  EXPECT_EQ(all.NumConnections(), 15);
}

TEST(Grow2D, CrossingLinesAreNotMerged) {
  cv::Mat mask = cv::Mat::zeros(300, 300, CV_8U);
  mask.setTo(255);
  // Two lines crossing at (150, 150) at 60 and 120 degrees... and 90: each
  // split at the crossing by a junction gap of 3 px on each side.
  for (double cross_deg : {90.0, 60.0, 40.0}) {
    const double a1 = kPi / 2 - cross_deg * kPi / 360, a2 = kPi / 2 + cross_deg * kPi / 360;
    const Eigen::Vector2f c(150, 150);
    std::vector<std::vector<Eigen::Vector2f>> lines = {
        Piece(c, a1, -120, -3), Piece(c, a1, 3, 120), Piece(c, a2, -120, -3), Piece(c, a2, 3, 120)};
    for (bool check : {false, true}) {
      auto segs = Segs(lines, mask);
      Grow2DOptions o;
      o.check_direction = check;
      auto strands = GrowAndConnect(&segs, {.mask = mask}, o, SegmentOptions());
      ASSERT_EQ(strands.size(), 2u) << cross_deg << " deg, check " << check;
      for (const auto& s : strands) {
        ASSERT_EQ(s.segment_ids.size(), 2u);
        // Pieces 0,1 form one line and 2,3 the other.
        EXPECT_EQ(s.segment_ids[0] / 2, s.segment_ids[1] / 2) << cross_deg << " deg";
      }
    }
  }
}

TEST(Grow2D, LateralOffsetTestSeparatesParallelLinesFromABrokenLine) {
  cv::Mat mask = cv::Mat(200, 200, CV_8U, cv::Scalar(255));
  // Two vertical lines 3 px apart, the second's head 10 px below the first's
  // tail: straight enough for the gap-angle test (17 deg), and the mutual
  // reach is the 3 px offset, under the 4 px connect distance.
  const std::vector<std::vector<Eigen::Vector2f>> parallel = {Piece({50, 10}, kPi / 2, 0, 50),
                                                              Piece({53, 70}, kPi / 2, 0, 50)};
  // A broken line: the same gap, no offset.
  const std::vector<std::vector<Eigen::Vector2f>> broken = {Piece({50, 10}, kPi / 2, 0, 50),
                                                            Piece({50, 70}, kPi / 2, 0, 50)};
  Grow2DOptions o;
  auto segs = Segs(parallel, mask);
  EXPECT_EQ(GrowAndConnect(&segs, {.mask = mask}, o, SegmentOptions()).size(), 1u);  // joined: wrong
  o.max_lateral_px = 2;
  segs = Segs(parallel, mask);
  EXPECT_EQ(GrowAndConnect(&segs, {.mask = mask}, o, SegmentOptions()).size(), 2u);
  segs = Segs(broken, mask);
  EXPECT_EQ(GrowAndConnect(&segs, {.mask = mask}, o, SegmentOptions()).size(), 1u);
}

TEST(Grow2D, EndsAndGapsMustFollowTheOrientationField) {
  cv::Mat mask = cv::Mat(200, 200, CV_8U, cv::Scalar(255));
  // A broken vertical line, gap 8 px.
  const std::vector<std::vector<Eigen::Vector2f>> broken = {Piece({50, 10}, kPi / 2, 0, 50),
                                                            Piece({50, 68}, kPi / 2, 0, 50)};
  cv::Mat vertical(200, 200, CV_32F, cv::Scalar(static_cast<float>(kPi / 2)));
  cv::Mat tilted(200, 200, CV_32F, cv::Scalar(static_cast<float>(kPi / 2 - 40 * kPi / 180)));
  Grow2DOptions o;
  o.max_end_field_deg = 20;
  o.max_gap_field_deg = 0;
  auto segs = Segs(broken, mask);
  EXPECT_EQ(GrowAndConnect(&segs, {.mask = mask, .images = {.orientation = vertical}}, o, SegmentOptions()).size(), 1u);
  segs = Segs(broken, mask);  // the ends are 40 deg off this field
  EXPECT_EQ(GrowAndConnect(&segs, {.mask = mask, .images = {.orientation = tilted}}, o, SegmentOptions()).size(), 2u);
  segs = Segs(broken, mask);  // no field: the test does not apply
  EXPECT_EQ(GrowAndConnect(&segs, {.mask = mask}, o, SegmentOptions()).size(), 1u);
  // The gap test alone (on by default, 20 deg): the field tilted 40 deg only around the gap.
  o = Grow2DOptions();
  EXPECT_EQ(o.max_gap_field_deg, 20.0);
  cv::Mat local = vertical.clone();
  local(cv::Rect(40, 55, 20, 20)).setTo(static_cast<float>(kPi / 2 - 40 * kPi / 180));
  segs = Segs(broken, mask);
  EXPECT_EQ(GrowAndConnect(&segs, {.mask = mask, .images = {.orientation = vertical}}, o, SegmentOptions()).size(), 1u);
  segs = Segs(broken, mask);
  EXPECT_EQ(GrowAndConnect(&segs, {.mask = mask, .images = {.orientation = local}}, o, SegmentOptions()).size(), 2u);
  o.max_gap_field_deg = 100;
  EXPECT_THROW(o.Check(), Error);
}

// A vertical line from y = 10 to 60 and on from y = 68 to 118 (gap 8 px), with
// a depth image that steps by `step_mm` at y = 64 (0.8 m above).
struct BrokenLineScene {
  cv::Mat mask = cv::Mat(200, 200, CV_8U, cv::Scalar(255));
  std::vector<std::vector<Eigen::Vector2f>> lines = {Piece({50, 10}, kPi / 2, 0, 50),
                                                     Piece({50, 68}, kPi / 2, 0, 50)};
  JoinImages images;
  explicit BrokenLineScene(double step_mm) {
    images.depth_m = cv::Mat(200, 200, CV_32F, cv::Scalar(0.8f));
    images.depth_m.rowRange(64, 200).setTo(static_cast<float>(0.8 + step_mm * 1e-3));
  }
};

TEST(Grow2D, DepthStepRuleSeparatesEndsAtDifferentDepths) {
  Grow2DOptions o;
  EXPECT_EQ(o.max_depth_step_mm, 0.0);  // off by default
  for (double step : {0.0, 2.0, 10.0}) {
    BrokenLineScene scene(step);
    auto segs = Segs(scene.lines, scene.mask);
    o.max_depth_step_mm = 0;  // off: joined whatever the depth
    EXPECT_EQ(GrowAndConnect(&segs, {.mask = scene.mask, .images = scene.images}, o, SegmentOptions()).size(), 1u);
    o.max_depth_step_mm = 4;  // a 10 mm step is two layers; 0 and 2 mm are one
    segs = Segs(scene.lines, scene.mask);
    EXPECT_EQ(GrowAndConnect(&segs, {.mask = scene.mask, .images = scene.images}, o, SegmentOptions()).size(),
              step < 4 ? 1u : 2u)
        << "step " << step << " mm";
  }
  // Depth unknown at one end (0 = none): the rule passes.
  BrokenLineScene scene(10.0);
  scene.images.depth_m.rowRange(64, 200).setTo(0.f);
  auto segs = Segs(scene.lines, scene.mask);
  EXPECT_EQ(GrowAndConnect(&segs, {.mask = scene.mask, .images = scene.images}, o, SegmentOptions()).size(), 1u);
  // No depth at all: likewise.
  segs = Segs(scene.lines, scene.mask);
  EXPECT_EQ(GrowAndConnect(&segs, {.mask = scene.mask}, o, SegmentOptions()).size(), 1u);
  o.max_depth_step_mm = -1;
  EXPECT_THROW(o.Check(), Error);
  o = Grow2DOptions();
  o.depth_end_px = 0;
  EXPECT_THROW(o.Check(), Error);
  // Images of the wrong type are refused.
  JoinImages bad;
  bad.depth_m = cv::Mat(200, 200, CV_16U, cv::Scalar(800));
  segs = Segs(scene.lines, scene.mask);
  EXPECT_THROW(GrowAndConnect(&segs, {.mask = scene.mask, .images = bad}, Grow2DOptions(), SegmentOptions()), Error);
}

TEST(Grow2D, CandidatesCarryTheJoinsCues) {
  BrokenLineScene scene(10.0);
  scene.images.color = cv::Mat(200, 200, CV_8UC3, cv::Scalar(100, 100, 100));
  scene.images.color.rowRange(64, 200).setTo(cv::Scalar(100, 100, 130));  // red +30 below
  scene.images.confidence = cv::Mat(200, 200, CV_32F, cv::Scalar(0.5f));
  scene.images.orientation = cv::Mat(200, 200, CV_32F, cv::Scalar(static_cast<float>(kPi / 2)));
  auto segs = Segs(scene.lines, scene.mask);
  std::vector<JoinCandidate> cands;
  auto strands = GrowAndConnect(
      &segs, {.mask = scene.mask, .images = scene.images, .candidates = &cands}, Grow2DOptions(),
      SegmentOptions());
  EXPECT_EQ(strands.size(), 1u);
  // Round 1 (reach 4 px) leaves the ends 4 px apart, at the connect distance:
  // no candidate; round 2 reaches and joins them.
  ASSERT_EQ(cands.size(), 1u);
  const JoinCandidate& c = cands[0];
  EXPECT_EQ(c.round, 2);
  EXPECT_TRUE(c.passed);
  EXPECT_TRUE(c.accepted);
  EXPECT_EQ(std::set<int>({c.segment_a, c.segment_b}), std::set<int>({0, 1}));
  EXPECT_NE(c.a_at_tail, c.b_at_tail);  // the upper one's tail meets the lower one's head
  EXPECT_NEAR(c.gap_px, 8.0, 0.5);
  EXPECT_NEAR(c.lateral_px, 0.0, 0.1);
  EXPECT_NEAR(c.turn_deg, 0.0, 1.0);
  EXPECT_NEAR(c.gap_field_deg, 0.0, 1.0);
  EXPECT_NEAR(c.depth_step_mm, 10.0, 0.01);
  EXPECT_NEAR(c.colour_step, 30.0, 0.01);
  EXPECT_NEAR(c.length_a, 50.0, 0.5);
  EXPECT_NEAR(c.length_b, 50.0, 0.5);
  EXPECT_NEAR(c.field_dev_a, 0.0, 0.5);
  EXPECT_NEAR(c.depth_jump_a, 0.0, 0.01);  // each segment lies on one layer
  EXPECT_NEAR(std::min(c.bright_a, c.bright_b), 100.0, 0.01);
  EXPECT_NEAR(std::max(c.bright_a, c.bright_b), 110.0, 0.01);
  EXPECT_NEAR(c.conf_a, 0.5, 1e-6);
}

TEST(Grow2D, DisabledKeepsOneStrandPerSegment) {
  cv::Mat mask = cv::Mat(100, 100, CV_8U, cv::Scalar(255));
  auto segs = Segs({Piece({50, 10}, kPi / 2, 0, 30), Piece({50, 10}, kPi / 2, 34, 70)}, mask);
  Grow2DOptions o;
  o.enabled = false;
  EXPECT_EQ(GrowAndConnect(&segs, {.mask = mask}, o, SegmentOptions()).size(), 2u);
  o.enabled = true;
  EXPECT_EQ(GrowAndConnect(&segs, {.mask = mask}, o, SegmentOptions()).size(), 1u);
  o.iterations = -1;
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace hairlab
