#include "recon/orientation.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/options.h"

namespace hairlab {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A sinusoidal grating whose ridges run along `theta` (strand direction,
// image coordinates, y down), wavelength `lambda` px.
cv::Mat Grating(int w, int h, double theta, double lambda) {
  cv::Mat g(h, w, CV_32F);
  const double nx = -std::sin(theta), ny = std::cos(theta);  // across the ridges
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      g.at<float>(y, x) = static_cast<float>(0.5 + 0.4 * std::cos(2 * kPi * (x * nx + y * ny) / lambda));
  return g;
}

double AngleDiff(double a, double b) {
  double d = std::fmod(std::abs(a - b), kPi);
  return std::min(d, kPi - d);
}

// Median and max error over the image centre.
void Errors(const OrientationField& f, double theta, double* median, double* max_err) {
  std::vector<double> e;
  const int m = 20;
  for (int y = m; y < f.orientation.rows - m; ++y)
    for (int x = m; x < f.orientation.cols - m; ++x)
      e.push_back(AngleDiff(f.orientation.at<float>(y, x), theta));
  std::sort(e.begin(), e.end());
  *median = e[e.size() / 2];
  *max_err = e.back();
}

// docs/references.md's kernel (Chai et al.), for gratings of wavelength 4 px,
// with the paper's bins (no sub-bin refinement).
OrientationOptions Chai() {
  OrientationOptions o;
  o.sigma_px = 1.8;
  o.gamma = 0.75;
  o.lambda_px = 4.0;
  o.downsample = 1;
  o.continuous = false;
  return o;
}

// Twice Chai's kernel at half resolution: the cheaper setting
// (OrientationOptions::downsample).
OrientationOptions HalfResolutionKernel() {
  OrientationOptions o;
  o.sigma_px = 3.2;
  o.gamma = 0.75;
  o.lambda_px = 8.0;
  o.downsample = 2;
  return o;
}

TEST(Orientation, ContinuousGratingUnderOneDegreeDefaultKernel) {
  const OrientationOptions o;  // pooled over 16 and 4 px, sub-bin refined
  ASSERT_TRUE(o.continuous);
  for (double deg : {0.0, 13.0, 47.5, 90.0, 101.0, 166.0}) {
    const double theta = deg * kPi / 180;
    // Large enough that the pooling window stays clear of the image border.
    OrientationField f =
        ComputeOrientationField(Grating(200, 200, theta, o.lambda_px), cv::Mat(), o);
    double med, mx;
    Errors(f, theta, &med, &mx);
    EXPECT_LT(mx * 180 / kPi, 1.0) << "grating at " << deg << " deg";
  }
}

TEST(Orientation, ContinuousGratingUnderOneDegree) {
  OrientationOptions o = Chai();
  o.continuous = true;
  // Pointwise (the pooled default kernel is the test above): pooling this
  // small kernel's rippling energies biases the refinement to ~1.1 deg.
  o.pool_sigma_px = 0;
  for (double deg : {0.0, 7.0, 23.0, 30.0, 47.5, 90.0, 101.0, 133.0, 171.0}) {
    const double theta = deg * kPi / 180;
    OrientationField f = ComputeOrientationField(Grating(96, 96, theta, 4.0), cv::Mat(), o);
    double med, mx;
    Errors(f, theta, &med, &mx);
    EXPECT_LT(mx * 180 / kPi, 1.0) << "grating at " << deg << " deg";
  }
}

TEST(Orientation, TenBinsWithinHalfABin) {
  OrientationOptions o = Chai();  // the paper's 10 bins
  for (double deg : {0.0, 8.9, 23.0, 30.0, 47.5, 100.0, 170.0}) {
    const double theta = deg * kPi / 180;
    OrientationField f = ComputeOrientationField(Grating(96, 96, theta, 4.0), cv::Mat(), o);
    double med, mx;
    Errors(f, theta, &med, &mx);
    EXPECT_LT(mx * 180 / kPi, 9.0) << "grating at " << deg << " deg";
    // The bin nearest the true angle.
    const double nearest = std::round(deg / 18.0) * 18.0;
    EXPECT_NEAR(f.orientation.at<float>(48, 48) * 180 / kPi, std::fmod(nearest, 180.0), 1e-3) << deg;
  }
}

TEST(Orientation, ManyOrientationsAndEvenKernel) {
  OrientationOptions o = Chai();
  o.num_orientations = 180;
  o.quadrature = false;
  const double theta = 61.3 * kPi / 180;
  OrientationField f = ComputeOrientationField(Grating(80, 80, theta, 4.0), cv::Mat(), o);
  // 1-degree bins; |even| is maximal at the ridge centres, noisier between.
  EXPECT_LT(AngleDiff(f.orientation.at<float>(40, 40), theta) * 180 / kPi, 1.0);
}

TEST(Orientation, MaskRestrictsAndConfidenceRanks) {
  OrientationOptions o = Chai();
  o.continuous = true;
  cv::Mat img = Grating(120, 100, 0.6, 4.0);
  // Right half: flat noise-free grey (no orientation).
  img(cv::Rect(60, 0, 60, 100)).setTo(0.5);
  cv::Mat mask = cv::Mat::zeros(100, 120, CV_8U);
  mask(cv::Rect(10, 10, 100, 80)).setTo(255);
  OrientationField f = ComputeOrientationField(img, mask, o);
  EXPECT_TRUE(std::isnan(f.orientation.at<float>(5, 5)));
  EXPECT_EQ(f.response.at<float>(5, 5), 0.f);
  EXPECT_FALSE(std::isnan(f.orientation.at<float>(50, 30)));
  EXPECT_GT(f.confidence.at<float>(50, 30), 0.5f);
  EXPECT_GT(f.response.at<float>(50, 30), 0.1f);
  EXPECT_LT(f.response.at<float>(50, 100), 1e-4f);
}

// A 200 x 200 grating at the default kernel's wavelength far below its pixel
// noise (amplitude 0.4, noise sigma 2: the shaded side of the default
// capture's hair is like this), seeded.
cv::Mat NoisyGrating(double theta) {
  cv::Mat img = Grating(200, 200, theta, OrientationOptions().lambda_px);
  cv::Mat noise(img.size(), CV_32F);
  cv::RNG rng(7);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 2.0);
  return img + noise;
}

// Energy pooling recovers the orientation that single responses lose.
TEST(Orientation, PoolingRecoversANoisyGrating) {
  const double theta = 100 * kPi / 180;
  const cv::Mat img = NoisyGrating(theta);
  OrientationOptions o;
  o.continuous = true;
  ASSERT_EQ(o.pool_sigma_px, 16.0);
  o.pool_fine_sigma_px = 0;  // one scale
  double pooled_median, pooled_max, raw_median, raw_max;
  Errors(ComputeOrientationField(img, cv::Mat(), o), theta, &pooled_median, &pooled_max);
  o.pool_sigma_px = 0;
  Errors(ComputeOrientationField(img, cv::Mat(), o), theta, &raw_median, &raw_max);
  EXPECT_LT(pooled_median * 180 / kPi, 4.0);
  EXPECT_GT(raw_median * 180 / kPi, 10.0);
}

// Ridges that wave like `wavy`'s strands (amplitude 13 px, period 65 px:
// 1 cm and 5 cm at 0.8 m from a 1080p camera). A 16 px pooling window mixes
// the orientations of a crest; with the default two scales the clean texture
// is conclusive at 4 px and the field follows the turns.
TEST(Orientation, TwoPoolingScalesFollowAWave) {
  const int w = 260, h = 260;
  const double amplitude = 13, k = 2 * kPi / 65, lambda = OrientationOptions().lambda_px;
  cv::Mat img(h, w, CV_32F);
  cv::Mat truth(h, w, CV_32F);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      // Ridges along the curves x = c + amplitude sin(k y).
      const double u = x - amplitude * std::sin(k * y);
      img.at<float>(y, x) = static_cast<float>(0.5 + 0.4 * std::cos(2 * kPi * u / lambda));
      truth.at<float>(y, x) = static_cast<float>(std::atan2(1.0, amplitude * k * std::cos(k * y)));
    }
  auto median_error_deg = [&](const OrientationOptions& o) {
    const OrientationField f = ComputeOrientationField(img, cv::Mat(), o);
    std::vector<double> e;
    for (int y = 40; y < h - 40; ++y)
      for (int x = 40; x < w - 40; ++x)
        e.push_back(AngleDiff(f.orientation.at<float>(y, x), truth.at<float>(y, x)));
    std::sort(e.begin(), e.end());
    return e[e.size() / 2] * 180 / kPi;
  };
  OrientationOptions o;
  o.continuous = true;
  ASSERT_EQ(o.pool_sigma_px, 16.0);
  ASSERT_EQ(o.pool_fine_sigma_px, 4.0);
  const double two_scales = median_error_deg(o);
  o.pool_fine_sigma_px = 0;
  const double coarse = median_error_deg(o);
  EXPECT_LT(two_scales, 8.0);           // 5.2 measured
  EXPECT_GT(coarse, 1.8 * two_scales);  // 15.9 measured
}

// Where the texture is too faint for the fine window (the noisy grating of
// PoolingRecoversANoisyGrating) its confidence stays low and the coarse
// scale decides nearly everywhere: two scales stay near the coarse one alone
// (3.3 against 2.8 deg median measured), while the fine scale alone is lost
// in the noise (22.8 deg).
TEST(Orientation, FaintTextureKeepsTheCoarseScale) {
  const double theta = 100 * kPi / 180;
  const cv::Mat img = NoisyGrating(theta);
  OrientationOptions o;
  o.continuous = true;
  double two_median, two_max, coarse_median, coarse_max, fine_median, fine_max;
  Errors(ComputeOrientationField(img, cv::Mat(), o), theta, &two_median, &two_max);
  o.pool_fine_sigma_px = 0;
  Errors(ComputeOrientationField(img, cv::Mat(), o), theta, &coarse_median, &coarse_max);
  o.pool_sigma_px = 4;
  Errors(ComputeOrientationField(img, cv::Mat(), o), theta, &fine_median, &fine_max);
  EXPECT_LT(two_median * 180 / kPi, 4.0);
  EXPECT_LT(two_median - coarse_median, 1.5 * kPi / 180);
  EXPECT_GT(fine_median, 2.5 * two_median);
}

// Ridges of wavelength `lambda` that zig-zag down the image: their
// direction alternates between 90 - `tilt_deg` and 90 + `tilt_deg` in bands
// `band` px tall (a wavy strand's crests, or layers crossing), the ridges
// continuous across the bands. Pixel noise of `noise` (seeded).
void ZigzagBands(int size, double band, double tilt_deg, double lambda, double noise, cv::Mat* img,
                 cv::Mat* truth) {
  img->create(size, size, CV_32F);
  truth->create(size, size, CV_32F);
  const double slope = std::tan(tilt_deg * kPi / 180);
  for (int y = 0; y < size; ++y) {
    // Offset of the ridges: a triangle wave of y with slopes +-slope.
    const double phase = std::fmod(y / band, 2.0);
    const double offset = slope * band * (phase < 1 ? phase : 2 - phase);
    const double dir = phase < 1 ? slope : -slope;  // dx/dy of the ridges
    for (int x = 0; x < size; ++x) {
      img->at<float>(y, x) = static_cast<float>(0.5 + 0.4 * std::cos(2 * kPi * (x - offset) / lambda));
      truth->at<float>(y, x) = static_cast<float>(std::atan2(1.0, dir));
    }
  }
  cv::Mat n(img->size(), CV_32F);
  cv::RNG rng(11);
  rng.fill(n, cv::RNG::NORMAL, 0.0, noise);
  *img += n;
}

// Median error over the image centre, skipping `guard` px either side of
// every band boundary (where the true direction jumps).
double BandMedianDeg(const OrientationField& f, const cv::Mat& truth, double band, int guard) {
  std::vector<double> e;
  for (int y = 24; y < truth.rows - 24; ++y) {
    const double d = std::fmod(y, band);
    if (d < guard || d > band - guard) continue;
    for (int x = 24; x < truth.cols - 24; ++x)
      e.push_back(AngleDiff(f.orientation.at<float>(y, x), truth.at<float>(y, x)));
  }
  std::sort(e.begin(), e.end());
  return e[e.size() / 2] * 180 / kPi;
}

// Two gratings that meet along a line, each keeping its own orientation up
// to a few pixels from where they meet (pooling must not carry one into the
// other), under the shaded side's pixel noise.
TEST(Orientation, TwoGratingsThatMeetKeepTheirOwnOrientations) {
  const int size = 240;
  const double a = 30 * kPi / 180, b = 120 * kPi / 180;
  cv::Mat img = Grating(size, size, a, 5.0);
  Grating(size, size, b, 5.0)(cv::Rect(size / 2, 0, size / 2, size)).copyTo(img(cv::Rect(size / 2, 0, size / 2, size)));
  cv::Mat noise(img.size(), CV_32F);
  cv::RNG rng(3);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 0.5);
  img += noise;
  const OrientationField f = ComputeOrientationField(img, cv::Mat(), OrientationOptions());
  std::vector<double> left, right;
  for (int y = 30; y < size - 30; ++y)
    for (int x = 30; x < size - 30; ++x) {
      if (std::abs(x - size / 2) < 12) continue;
      (x < size / 2 ? left : right).push_back(AngleDiff(f.orientation.at<float>(y, x), x < size / 2 ? a : b));
    }
  for (auto* side : {&left, &right}) {
    std::sort(side->begin(), side->end());
    EXPECT_LT((*side)[side->size() / 2] * 180 / kPi, 2.0);
    EXPECT_LT((*side)[side->size() * 95 / 100] * 180 / kPi, 10.0);
  }
}

// Bands 24 px tall whose ridges turn by 60 deg from one band to the next (a
// wave's crests at 1080p, 0.8 m): the default field resolves the bands; a
// twice-as-large kernel at half resolution blurs them toward the mean
// direction.
TEST(Orientation, ZigzagBandsAreResolvedBandByBand) {
  const double band = 24;
  cv::Mat img, truth;
  ZigzagBands(240, band, 30.0, 5.0, 0.5, &img, &truth);
  const double now_deg =
      BandMedianDeg(ComputeOrientationField(img, cv::Mat(), OrientationOptions()), truth, band, 6);
  const double before_deg = BandMedianDeg(
      ComputeOrientationField(img, cv::Mat(), HalfResolutionKernel()), truth, band, 6);
  EXPECT_LT(now_deg, 3.0);      // 1.0 measured
  EXPECT_GT(before_deg, 20.0);  // 38 measured: the 26 px kernel spans a band and a half
}

TEST(Orientation, MatchesOpenCVBankArgmax) {
  // The fast bank (separable terms, box restriction) picks the same bins as the
  // getGaborKernel + filter2D reference on a grating.
  OrientationOptions o = Chai();
  o.quadrature = false;
  const double theta = 40 * kPi / 180;
  cv::Mat g = Grating(90, 90, theta, 4.0);
  OrientationField fast = ComputeOrientationField(g, cv::Mat(), o);
  OrientationField ref = ReferenceGaborBank(g, o);
  EXPECT_NEAR(fast.orientation.at<float>(45, 45), ref.orientation.at<float>(45, 45), 1e-5);
  EXPECT_NEAR(ref.orientation.at<float>(45, 45) * 180 / kPi, 36.0, 1e-3);
}

TEST(Orientation, OptionsAreChecked) {
  OrientationOptions o;
  o.num_orientations = 1;
  EXPECT_THROW(o.Check(), Error);
  o.num_orientations = 181;
  EXPECT_THROW(o.Check(), Error);
  o = OrientationOptions();
  o.downsample = 2;
  o.lambda_px = 4;  // 2 px at half resolution: below Nyquist
  EXPECT_THROW(o.Check(), Error);
  OrientationOptions p;
  SetOption(&p, "continuous=true");
  SetOption(&p, "num_orientations=36");
  EXPECT_TRUE(p.continuous);
  EXPECT_EQ(p.num_orientations, 36);
  EXPECT_THROW(SetOption(&p, "num_orientation=3"), Error);
}

}  // namespace
}  // namespace hairlab
