#include "recon/hair_mask.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "recon/pipeline2d_testing.h"

namespace hairlab {
namespace {

double IoU(const cv::Mat& a, const cv::Mat& b) {
  const double i = cv::countNonZero(a & b), u = cv::countNonZero(a | b);
  return u > 0 ? i / u : 1.0;
}

TEST(HairMask, DepthForegroundProjectsTheNearLayer) {
  const testing2d::SyntheticView v = testing2d::MakeSyntheticView();
  MaskOptions o;
  // The sphere is under 2 % of the depth image: its front is given, as
  // ComputeHairMask does with the head found.
  const cv::Mat fg = DepthForegroundInColor(v.sensor, v.frames.depth_mm, o, nullptr, cv::Mat(),
                                            nullptr, 0.75);
  // The near layer is the head disc (hair + face), not the wall.
  EXPECT_GT(IoU(fg, v.head_color), 0.85) << cv::countNonZero(fg) << " fg px, " << cv::countNonZero(v.head_color) << " head px, " << cv::countNonZero(fg & v.head_color) << " both";
}

TEST(HairMask, ComputedMaskFindsTheTexturedHair) {
  const testing2d::SyntheticView v = testing2d::MakeSyntheticView();
  MaskOptions o;
  MaskSummary sum;
  const cv::Mat m = ComputeHairMask(v.sensor, v.frames, o, &sum);
  EXPECT_GT(IoU(m, v.hair_color), 0.85) << sum.BriefReport();
}

TEST(HairMask, CollapsedGrabCutFallsBackToItsSeed) {
  cv::Mat seed = cv::Mat::zeros(40, 40, CV_8U);
  seed(cv::Rect(10, 10, 20, 20)).setTo(255);  // 400 px
  bool collapsed = false;
  // Empty: collapsed, the seed comes back.
  const cv::Mat empty = cv::Mat::zeros(40, 40, CV_8U);
  EXPECT_EQ(cv::countNonZero(GrabCutOrSeed(empty, seed, 0.5, &collapsed) != seed), 0);
  EXPECT_TRUE(collapsed);
  // 180 px < 0.5 x 400: collapsed; 240 px: GrabCut's own result is kept.
  cv::Mat small = cv::Mat::zeros(40, 40, CV_8U);
  small(cv::Rect(10, 10, 20, 9)).setTo(255);
  GrabCutOrSeed(small, seed, 0.5, &collapsed);
  EXPECT_TRUE(collapsed);
  cv::Mat kept = cv::Mat::zeros(40, 40, CV_8U);
  kept(cv::Rect(10, 10, 20, 12)).setTo(255);
  EXPECT_EQ(cv::countNonZero(GrabCutOrSeed(kept, seed, 0.5, &collapsed) != kept), 0);
  EXPECT_FALSE(collapsed);
  // 0: GrabCut is always trusted.
  GrabCutOrSeed(empty, seed, 0.0, &collapsed);
  EXPECT_FALSE(collapsed);
  EXPECT_THROW(GrabCutOrSeed(empty, cv::Mat::zeros(10, 10, CV_8U), 0.5, &collapsed), Error);
}

TEST(HairMask, CaptureMaskIsUsedWhenAskedAndDisabledMeansEverything) {
  testing2d::SyntheticView v = testing2d::MakeSyntheticView();
  v.frames.mask = cv::Mat::zeros(v.frames.color.size(), CV_8U);
  cv::rectangle(v.frames.mask, {100, 100}, {300, 400}, 255, -1);
  MaskOptions o;
  EXPECT_EQ(cv::countNonZero(ComputeHairMask(v.sensor, v.frames, o)), 201 * 301);
  o.use_capture_mask = false;
  EXPECT_NE(cv::countNonZero(ComputeHairMask(v.sensor, v.frames, o)), 201 * 301);
  o.enabled = false;
  EXPECT_EQ(cv::countNonZero(ComputeHairMask(v.sensor, v.frames, o)), 1920 * 1080);
  MaskOptions bad;
  bad.max_depth_m = 0.1;
  EXPECT_THROW(bad.Check(), Error);
}

// A hair disc (radius 150 px, fine bright-on-dark strands, softened by a
// 1 px blur) on a grey wall with sensor noise; a 12 px wide vertical gap
// through the hair shows the wall. `hair` is the true hair region.
struct GapScene {
  cv::Mat color, hair, gap;
  cv::Point centre{320, 300};
  int radius = 150;
};

GapScene MakeGapScene() {
  GapScene s;
  s.color = cv::Mat(600, 640, CV_8UC3, cv::Scalar(150, 155, 160));
  s.hair = cv::Mat::zeros(s.color.size(), CV_8U);
  s.gap = cv::Mat::zeros(s.color.size(), CV_8U);
  for (int y = 0; y < s.color.rows; ++y)
    for (int x = 0; x < s.color.cols; ++x) {
      if (std::hypot(x - s.centre.x, y - s.centre.y) >= s.radius) continue;
      if (std::abs(x - (s.centre.x + 40)) < 6) {
        s.gap.at<uchar>(y, x) = 255;
        continue;
      }
      s.hair.at<uchar>(y, x) = 255;
      const double stripe = 0.5 + 0.5 * std::cos(2 * 3.14159265 * x / 6.0);
      const int g = static_cast<int>(30 + 60 * stripe);
      s.color.at<cv::Vec3b>(y, x) = cv::Vec3b(g / 3, g / 2, g);
    }
  cv::GaussianBlur(s.color, s.color, cv::Size(), 1.0);
  cv::Mat noise(s.color.size(), CV_16SC3);
  cv::RNG rng(7);
  rng.fill(noise, cv::RNG::NORMAL, 0, 6);
  cv::Mat c16;
  s.color.convertTo(c16, CV_16SC3);
  cv::Mat(c16 + noise).convertTo(s.color, CV_8UC3);
  return s;
}

// Distance (px) from the centre along a ray to the last mask pixel.
double OutlineRadius(const cv::Mat& m, cv::Point c, double angle) {
  double last = 0;
  for (double r = 0; r < 300; r += 0.5) {
    const int x = static_cast<int>(std::lround(c.x + r * std::cos(angle)));
    const int y = static_cast<int>(std::lround(c.y + r * std::sin(angle)));
    if (x < 0 || y < 0 || x >= m.cols || y >= m.rows) break;
    if (m.at<uchar>(y, x)) last = r;
  }
  return last;
}

TEST(HairMask, RefinementRecoversAMissedRimWithin2Px) {
  const GapScene s = MakeGapScene();
  // The coarse mask misses a 12 px rim (what the quarter-size GrabCut loses).
  cv::Mat m = cv::Mat::zeros(s.color.size(), CV_8U);
  cv::circle(m, s.centre, s.radius - 12, 255, -1);
  MaskOptions o;
  RefineHairMask(s.color, o, &m);
  // Along rays away from the gap, the outline is back at the true radius.
  for (double a : {0.3, 1.2, 2.0, 2.8, 3.6, 4.4, 5.2}) {
    EXPECT_NEAR(OutlineRadius(m, s.centre, a), s.radius, 2.0) << "angle " << a;
  }
  EXPECT_GT(IoU(m, s.hair), 0.95);
}

TEST(HairMask, RefinementCarvesABackgroundGapThroughTheHair) {
  const GapScene s = MakeGapScene();
  // The coarse mask is the whole disc: the gap filled, as FillHoles and the
  // closing leave it.
  cv::Mat m = cv::Mat::zeros(s.color.size(), CV_8U);
  cv::circle(m, s.centre, s.radius, 255, -1);
  const double gap_px = cv::countNonZero(s.gap);
  EXPECT_EQ(cv::countNonZero(m & s.gap), gap_px);
  MaskOptions o;
  RefineHairMask(s.color, o, &m);
  // The 11 px gap is carved to within the 1 px blur of its edges: its 7 px
  // core entirely, its whole width for the most part.
  cv::Mat core;
  cv::erode(s.gap, core, cv::getStructuringElement(cv::MORPH_RECT, {5, 1}));
  EXPECT_LT(cv::countNonZero(m & core), 0.02 * cv::countNonZero(core));
  EXPECT_LT(cv::countNonZero(m & s.gap), 0.25 * gap_px);
  EXPECT_GT(cv::countNonZero(m & s.hair), 0.97 * cv::countNonZero(s.hair));
  MaskOptions bad;
  bad.refine_bins = 20;
  EXPECT_THROW(bad.Check(), Error);
}

// Paints skin (BGR 120, 150, 190 with sigma 6 noise from `seed`) into
// `color` where `where` is set.
void PaintSkin(const cv::Mat& where, uint64_t seed, cv::Mat* color) {
  cv::Mat skin(color->size(), CV_8UC3, cv::Scalar(120, 150, 190));
  cv::Mat noise(color->size(), CV_16SC3);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0, 6);
  cv::Mat s16;
  skin.convertTo(s16, CV_16SC3);
  cv::Mat(s16 + noise).convertTo(skin, CV_8UC3);
  skin.copyTo(*color, where);
}

// Skin seen through two holes in the hair (the crown's scalp, a neck between
// wisps): inside the coarse mask and more than refine_inset_px deep, so the
// sure-hair sample holds their colour and colour alone keeps them. Only hole
// A is bright in IR (5x the hair's, as skin against dark hair); the gap
// sample it gives carves hole B too, which has no IR at all (dropout).
TEST(HairMask, IrBrightSkinHolesAreCarvedAndTeachTheirColour) {
  GapScene s = MakeGapScene();
  const cv::Point a(s.centre.x - 60, s.centre.y - 40), b(s.centre.x - 50, s.centre.y + 70);
  cv::Mat holes = cv::Mat::zeros(s.color.size(), CV_8U), hole_a = holes.clone();
  cv::circle(hole_a, a, 20, 255, -1);
  cv::circle(holes, b, 20, 255, -1);
  holes |= hole_a;
  PaintSkin(holes, 11, &s.color);
  const cv::Mat hair = s.hair & ~holes;
  cv::Mat ir = cv::Mat::zeros(s.color.size(), CV_32F);
  ir.setTo(1.0f, s.hair);
  ir.setTo(5.0f, hole_a);
  ir.setTo(0.0f, holes & ~hole_a);
  cv::Mat disc = cv::Mat::zeros(s.color.size(), CV_8U);
  cv::circle(disc, s.centre, s.radius, 255, -1);
  cv::Mat core;  // the holes less the 2 px their blurred edges take
  cv::erode(holes, core, cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5}));
  const double core_px = cv::countNonZero(core);
  MaskOptions o;
  // Without IR the holes stay hair.
  cv::Mat m = disc.clone();
  RefineHairMask(s.color, o, &m);
  EXPECT_GT(cv::countNonZero(m & core), 0.9 * core_px);
  // With it both are carved, the hair kept.
  m = disc.clone();
  RefineHairMask(s.color, o, &m, ir);
  cv::Mat core_b = core & ~hole_a;
  EXPECT_LT(cv::countNonZero(m & core), 0.02 * core_px);
  EXPECT_LT(cv::countNonZero(m & core_b), 0.02 * cv::countNonZero(core_b));
  EXPECT_GT(cv::countNonZero(m & hair), 0.97 * cv::countNonZero(hair));
  // The sample alone (no penalty) carves both holes; the ratio 0 turns it off.
  o.refine_ir_penalty = 0;
  m = disc.clone();
  RefineHairMask(s.color, o, &m, ir);
  EXPECT_LT(cv::countNonZero(m & core), 0.02 * core_px);
  o.refine_ir_ratio = 0;
  m = disc.clone();
  RefineHairMask(s.color, o, &m, ir);
  EXPECT_GT(cv::countNonZero(m & core), 0.9 * core_px);
  // A bright sample under refine_ir_min_px is no sample: hole B stays.
  o.refine_ir_ratio = 3;
  o.refine_ir_min_px = 2000;
  m = disc.clone();
  RefineHairMask(s.color, o, &m, ir);
  EXPECT_GT(cv::countNonZero(m & core_b), 0.9 * cv::countNonZero(core_b));
  EXPECT_THROW(RefineHairMask(s.color, o, &m, cv::Mat::zeros(10, 10, CV_32F)), Error);
  MaskOptions bad;
  bad.refine_ir_weight = -0.5;
  EXPECT_THROW(bad.Check(), Error);
}

// A face filling most of the mask (a side view of short hair): its IR, 3.5x
// the hair's, is the mask's median, so against the whole mask nothing looks
// bright and the skin stays hair; against the hair at the top of the head
// (refine_ir_reference "head": the upper half of the head's disc) the skin is
// carved and the hair kept.
TEST(HairMask, IrMedianFromTheHeadTopCarvesAFaceFillingTheMask) {
  GapScene s = MakeGapScene();
  cv::Mat face = cv::Mat::zeros(s.color.size(), CV_8U);
  cv::rectangle(face, {0, s.centre.y - 60}, {s.color.cols, s.color.rows}, 255, -1);
  face &= s.hair | s.gap;
  PaintSkin(face, 13, &s.color);
  cv::Mat disc = cv::Mat::zeros(s.color.size(), CV_8U);
  cv::circle(disc, s.centre, s.radius, 255, -1);
  const cv::Mat hair = disc & ~face;
  ASSERT_GT(cv::countNonZero(face), cv::countNonZero(hair));  // the face is most of the mask
  cv::Mat ir = cv::Mat::zeros(s.color.size(), CV_32F);
  ir.setTo(1.0f, hair);
  ir.setTo(3.5f, face);
  cv::Mat top = disc.clone();
  top(cv::Rect(0, s.centre.y, top.cols, top.rows - s.centre.y)).setTo(0);
  cv::Mat face_core;
  cv::erode(face, face_core, cv::getStructuringElement(cv::MORPH_ELLIPSE, {9, 9}));
  const MaskOptions o;
  cv::Mat m = disc.clone();
  RefineHairMask(s.color, o, &m, ir);
  EXPECT_GT(cv::countNonZero(m & face_core), 0.9 * cv::countNonZero(face_core));
  m = disc.clone();
  RefineHairMask(s.color, o, &m, ir, top);
  EXPECT_LT(cv::countNonZero(m & face_core), 0.05 * cv::countNonZero(face_core));
  EXPECT_GT(cv::countNonZero(m & hair), 0.9 * cv::countNonZero(hair));
  EXPECT_THROW(RefineHairMask(s.color, o, &m, ir, cv::Mat::zeros(10, 10, CV_8U)), Error);
  MaskOptions bad;
  bad.refine_ir_reference = "disc";
  EXPECT_THROW(bad.Check(), Error);
  bad = MaskOptions();
  bad.texture_reference = "disc";
  EXPECT_THROW(bad.Check(), Error);
}

// What refine_collapsed_band_px relies on: from a seed far smaller than the
// hair (a collapsed GrabCut's textured seed), a refinement reaching 200 px
// finds the whole disc; the usual 40 px stops 40 px beyond the seed.
TEST(HairMask, AWideRefinementBandGrowsASmallSeedToTheHair) {
  const GapScene s = MakeGapScene();
  cv::Mat seed = cv::Mat::zeros(s.color.size(), CV_8U);
  cv::circle(seed, s.centre, 60, 255, -1);
  MaskOptions o;
  cv::Mat m = seed.clone();
  RefineHairMask(s.color, o, &m);
  EXPECT_LE(OutlineRadius(m, s.centre, 2.8), 60 + o.refine_band_px + 1.0);
  o.refine_band_px = 200;
  m = seed.clone();
  RefineHairMask(s.color, o, &m);
  for (double a : {0.3, 1.2, 2.0, 2.8, 3.6, 4.4, 5.2})
    EXPECT_NEAR(OutlineRadius(m, s.centre, a), s.radius, 2.0) << "angle " << a;
  EXPECT_GT(IoU(m, s.hair), 0.9);
  MaskOptions bad;
  bad.refine_collapsed_band_px = -1;
  EXPECT_THROW(bad.Check(), Error);
}

}  // namespace
}  // namespace hairlab
