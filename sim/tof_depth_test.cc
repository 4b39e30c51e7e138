#include "sim/tof_depth.h"

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/parallel.h"
#include "core/rng.h"
#include "sim/embree_scene.h"

namespace hairlab {
namespace {

// A square plane facing the camera at the origin (camera frame = world frame),
// through (0, 0, z), tilted by theta about the camera's y axis.
SceneGeometry Plane(double z, double theta, double reflectance, SceneOptions* options) {
  SceneGeometry g;
  SolidPart part;
  part.surface = Surface::kWall;
  part.material.ir_reflectance = reflectance;
  const Eigen::Vector3d c(0, 0, z);
  const Eigen::Vector3d u(std::cos(theta), 0, std::sin(theta));  // in-plane, tilted
  const Eigen::Vector3d v(0, 1, 0);
  const double s = 20.0 * z;
  for (auto [a, b] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}})
    part.mesh.vertices.push_back((c + s * (a * u + b * v)).cast<float>());
  part.mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  g.solids.push_back(part);
  options->room.enabled = false;
  return g;
}

DepthView CentreView(double offset_mm = 0) {
  DepthView v;
  v.camera = CameraModel::KinectV2Depth();
  v.world_from_depth = Rigid3::Identity();
  v.true_offset_mm = offset_mm;
  return v;
}

double Fankhauser(double z, double theta) {
  return 1.5 - 0.5 * z + 0.3 * z * z +
         0.1 * std::pow(z, 1.5) * theta * theta / ((M_PI / 2 - theta) * (M_PI / 2 - theta));
}

struct PlaneStats {
  double median_mm = 0, sigma_mm = 0, valid_share = 0;
};

// Residual statistics of depth against the noise-free truth in `roi`.
PlaneStats Measure(const DepthFrame& f, cv::Rect roi, double offset_mm) {
  std::vector<double> values, residuals;
  int total = 0;
  for (int y = roi.y; y < roi.y + roi.height; ++y)
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      ++total;
      const uint16_t d = f.depth_mm.at<uint16_t>(y, x);
      if (d == 0) continue;
      values.push_back(d);
      residuals.push_back(d - offset_mm - 1000.0 * f.truth_depth_m.at<float>(y, x));
    }
  PlaneStats s;
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  s.median_mm = values[values.size() / 2];
  double mean = 0;
  for (double r : residuals) mean += r;
  mean /= residuals.size();
  double var = 0;
  for (double r : residuals) var += (r - mean) * (r - mean);
  s.sigma_mm = std::sqrt(var / residuals.size());
  s.valid_share = static_cast<double>(values.size()) / total;
  return s;
}

TEST(TofDepth, ResolvesSingleReturnsOverTheUnambiguousRange) {
  for (double d : {0.5, 0.8, 1.0, 2.345, 4.4, 9.0, 15.0}) {
    std::array<std::complex<double>, 3> p;
    for (int f = 0; f < 3; ++f)
      p[f] = std::polar(50.0, 4 * M_PI * kKinectV2FrequenciesHz[f] * d / kSpeedOfLight);
    const TofResolve r = ResolveTofPhasors(p);
    EXPECT_NEAR(r.distance_m, d, 1e-9) << d;
    EXPECT_TRUE(r.dealias_ok);
    EXPECT_NEAR(r.dealias_distance_rad, 0.0, 1e-6);
  }
}

TEST(TofDepth, MixedReturnsFarApartFailTheDealiasCheck) {
  // Equal returns at 0.8 m and 1.8 m (a silhouette against the wall).
  std::array<std::complex<double>, 3> p{};
  for (double d : {0.8, 1.8})
    for (int f = 0; f < 3; ++f)
      p[f] += std::polar(20.0, 4 * M_PI * kKinectV2FrequenciesHz[f] * d / kSpeedOfLight);
  EXPECT_FALSE(ResolveTofPhasors(p).dealias_ok);
  // Returns 1 cm apart (inside a hair volume) stay consistent, between the two.
  std::array<std::complex<double>, 3> q{};
  for (double d : {0.80, 0.81})
    for (int f = 0; f < 3; ++f)
      q[f] += std::polar(20.0, 4 * M_PI * kKinectV2FrequenciesHz[f] * d / kSpeedOfLight);
  const TofResolve r = ResolveTofPhasors(q);
  EXPECT_TRUE(r.dealias_ok);
  EXPECT_NEAR(r.distance_m, 0.805, 1e-3);
}

// The unpruned search over every wrap count (the definition ResolveTofPhasors
// prunes): the same arithmetic per candidate, every (n0, n1) visited.
TofResolve FullSearch(const std::array<std::complex<double>, 3>& phasors) {
  constexpr double kTwoPi = 2.0 * M_PI;
  TofResolve r;
  std::array<double, 3> phase{};
  for (int f = 0; f < 3; ++f) {
    r.amplitude[f] = std::sqrt(std::norm(phasors[f]));
    double p = std::arg(phasors[f]);
    if (p < 0) p += kTwoPi;
    phase[f] = p;
  }
  const double fnorm = std::sqrt(80.0 * 80.0 + 16.0 * 16.0 + 120.0 * 120.0);
  const std::array<double, 3> u{80.0 / fnorm, 16.0 / fnorm, 120.0 / fnorm};
  std::array<double, 3> k{};
  for (int f = 0; f < 3; ++f) k[f] = 4.0 * M_PI * kKinectV2FrequenciesHz[f] / kSpeedOfLight;
  const double knorm = std::sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]);
  double best_perp2 = 1e300, best_proj = 0;
  for (int n1 = 0; n1 < 2; ++n1)
    for (int n0 = 0; n0 < 10; ++n0) {
      const double p0 = phase[0] + kTwoPi * n0;
      const double p1 = phase[1] + kTwoPi * n1;
      const double d0 = p0 / k[0];
      int n2 = static_cast<int>(std::lround((d0 * k[2] - phase[2]) / kTwoPi));
      n2 = std::clamp(n2, 0, 14);
      for (int dn = -1; dn <= 1; ++dn) {
        const int m2 = n2 + dn;
        if (m2 < 0 || m2 >= 15) continue;
        const double p2 = phase[2] + kTwoPi * m2;
        const double proj = p0 * u[0] + p1 * u[1] + p2 * u[2];
        const double perp2 = p0 * p0 + p1 * p1 + p2 * p2 - proj * proj;
        if (perp2 < best_perp2) {
          best_perp2 = perp2;
          best_proj = proj;
        }
      }
    }
  r.dealias_distance_rad = std::sqrt(std::max(0.0, best_perp2));
  r.distance_m = best_proj / knorm;
  const double amax = std::max({r.amplitude[0], r.amplitude[1], r.amplitude[2]});
  r.dealias_ok = r.dealias_distance_rad <= DealiasTolerance(amax);
  return r;
}

TEST(TofDepth, PrunedSearchEqualsTheFullSearchBitForBit) {
  // Mixtures of one to three returns anywhere in the unambiguous range, weak
  // and strong, with phasor noise from clean to overwhelming; and degenerate
  // sums (zero, exact axes).
  Rng rng(77);
  std::vector<std::array<std::complex<double>, 3>> cases;
  for (int i = 0; i < 300000; ++i) {
    std::array<std::complex<double>, 3> p{};
    const int returns = 1 + static_cast<int>(rng.UniformInt(3));
    for (int j = 0; j < returns; ++j) {
      const double d = rng.Uniform(0.2, 19.0);
      const double amp = std::exp(rng.Uniform(std::log(0.5), std::log(500.0)));
      for (int f = 0; f < 3; ++f)
        p[f] += std::polar(amp, 4 * M_PI * kKinectV2FrequenciesHz[f] * d / kSpeedOfLight);
    }
    const double sigma = std::exp(rng.Uniform(std::log(1e-3), std::log(300.0)));
    for (int f = 0; f < 3; ++f) p[f] += std::complex<double>(rng.Normal(), rng.Normal()) * sigma;
    cases.push_back(p);
  }
  cases.push_back({});
  using C = std::complex<double>;
  cases.push_back({C(1, 0), C(0, 1), C(-1, 0)});
  cases.push_back({C(0, -1), C(1e-300, 0), C(5, 0)});
  int mismatches = 0;
  for (const auto& p : cases) {
    const TofResolve a = ResolveTofPhasors(p), b = FullSearch(p);
    const bool same = a.distance_m == b.distance_m &&
                      a.dealias_distance_rad == b.dealias_distance_rad &&
                      a.dealias_ok == b.dealias_ok && a.amplitude == b.amplitude;
    if (!same && ++mismatches <= 5)
      ADD_FAILURE() << "phasors " << p[0] << " " << p[1] << " " << p[2] << ": distance "
                    << a.distance_m << " vs " << b.distance_m << ", dealias "
                    << a.dealias_distance_rad << " vs " << b.dealias_distance_rad;
  }
  EXPECT_EQ(mismatches, 0) << "of " << cases.size();
}

TEST(TofDepth, DealiasToleranceFollowsLibfreenect2) {
  EXPECT_NEAR(DealiasTolerance(10.0), 0.6108653, 1e-6);    // clamped at 35 deg
  EXPECT_NEAR(DealiasTolerance(5000.0), 0.3490659, 1e-6);  // clamped at 20 deg
}

TEST(TofDepth, PlaneAtOneMetreGivesMedianThousandMillimetres) {
  SceneOptions options;
  const EmbreeScene scene(Plane(1.0, 0.0, 0.8, &options), options);
  DepthModelOptions depth;
  const cv::Rect roi(192, 148, 128, 128);
  const DepthFrame f = RenderDepth(scene, CentreView(0.0), depth, 11, roi);
  const PlaneStats s = Measure(f, roi, 0.0);
  // The plane's planar depth is 1 m everywhere (it faces the camera).
  EXPECT_NEAR(s.median_mm, 1000.0, 1.0);
  EXPECT_GT(s.valid_share, 0.999);
  EXPECT_NEAR(s.sigma_mm, Fankhauser(1.0, 0.0), 0.2 * Fankhauser(1.0, 0.0));
  // With a +20 mm systematic offset the sensor reads 1020.
  const DepthFrame g = RenderDepth(scene, CentreView(20.0), depth, 11, roi);
  EXPECT_NEAR(Measure(g, roi, 0.0).median_mm, 1020.0, 1.0);
  // The IR amplitude of a 0.8 plane at 1 m: gain * 0.8 = 160 per frequency.
  EXPECT_NEAR(f.ir.at<uint16_t>(212, 256), 16.0 * 160.0, 16.0 * 160.0 * 0.05);
}

// A shared ray table gives the same frame as the one RenderDepth builds; a
// table of another pose is refused, naming the view's field.
TEST(TofDepth, SharedRayTableMustBeTheViewsOwn) {
  SceneOptions options;
  const EmbreeScene scene(Plane(1.0, 0.0, 0.8, &options), options);
  DepthModelOptions depth;
  const cv::Rect roi(192, 148, 64, 64);
  DepthView view = CentreView();
  const DepthFrame own = RenderDepth(scene, view, depth, 11, roi);
  view.rays = std::make_shared<const CameraRays>(view.camera, view.world_from_depth);
  const DepthFrame shared = RenderDepth(scene, view, depth, 11, roi);
  EXPECT_EQ(cv::norm(own.depth_mm, shared.depth_mm, cv::NORM_INF), 0.0);
  Rigid3 moved = view.world_from_depth;
  moved.translation.x() += 0.01;
  view.rays = std::make_shared<const CameraRays>(view.camera, moved);
  try {
    RenderDepth(scene, view, depth, 11, roi);
    ADD_FAILURE() << "a table of another pose was used";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("DepthView::rays"), std::string::npos) << e.what();
  }
}

TEST(TofDepth, NoiseFollowsFankhauserWithinTwentyPercent) {
  DepthModelOptions depth;
  depth.edge_filter = false;  // the plane has no edges; keep every pixel
  for (double z : {0.7, 1.0, 2.0, 3.0}) {
    for (double theta_deg : {0.0, 45.0, 70.0}) {
      const double theta = theta_deg * M_PI / 180.0;
      SceneOptions options;
      const EmbreeScene scene(Plane(z, theta, 0.8, &options), options);
      // A narrow column band: across a tilted plane the depth changes with x.
      const cv::Rect roi(252, 84, 8, 256);
      const DepthFrame f = RenderDepth(scene, CentreView(), depth, 5, roi);
      const PlaneStats s = Measure(f, roi, 0.0);
      const double expected = Fankhauser(z, theta);
      std::printf("[ info ] z %.1f m theta %2.0f deg: sigma %.2f mm, Fankhauser %.2f mm (%.2f)\n", z,
                  theta_deg, s.sigma_mm, expected, s.sigma_mm / expected);
      EXPECT_GT(s.valid_share, 0.99) << z << " m " << theta_deg << " deg";
      EXPECT_NEAR(s.sigma_mm / expected, 1.0, 0.2)
          << z << " m " << theta_deg << " deg: sigma " << s.sigma_mm << " mm, model " << expected;
    }
  }
}

// A curtain of vertical fibres 0.8 m in front of the camera, nothing behind.
SceneGeometry Curtain(SceneOptions* options) {
  SceneGeometry g;
  g.fibre_radius_m = 40e-6f;
  options->room.enabled = false;
  int id = 0;
  // 3 layers, 0.4 mm apart within a layer: each layer covers ~20 % of a line of sight.
  for (int layer = 0; layer < 3; ++layer)
    for (int i = 0; i < 500; ++i) {
      const float x = -0.1f + i * 0.0004f + layer * 0.00013f;
      const float z = 0.8f + layer * 0.004f;
      std::vector<Eigen::Vector3f> pts;
      for (int k = 0; k <= 20; ++k) pts.emplace_back(x, -0.1f + k * 0.01f, z);
      g.hair.AddStrand(pts);
      g.strand_ids.push_back(id++);
    }
  return g;
}

TEST(TofDepth, DarkHairLosesMoreDepthThanBlonde) {
  DepthModelOptions depth;
  const cv::Rect roi(216, 172, 80, 80);  // inside the curtain
  double valid[2];
  for (int k = 0; k < 2; ++k) {
    SceneOptions options;
    options.hair.albedo_variation = 0.0;
    options.hair.ir_reflectance = k == 0 ? 0.03 : 0.4;  // dark, blonde (scenes/*.json)
    const EmbreeScene scene(Curtain(&options), options);
    const DepthFrame f = RenderDepth(scene, CentreView(), depth, 3, roi);
    valid[k] = static_cast<double>(f.valid) / f.pixels;
    std::printf("[ info ] hair ir_reflectance %.2f: %.1f %% of curtain pixels valid (%s)\n",
                options.hair.ir_reflectance, 100 * valid[k], f.BriefReport().c_str());
  }
  EXPECT_LT(valid[0], valid[1] - 0.3);
  EXPECT_GT(valid[1], 0.9);
}

TEST(TofDepth, FibreTransmittanceFallsWithAbsorptionAndDarkHairAbsorbsMore) {
  // No absorption: Fresnel in and out alone (about 0.86 at eta 1.55).
  EXPECT_NEAR(FibreTransmittance(0.0, 0.0), 0.86, 0.02);
  const double dark = FibreAbsorptionPerRadius(0.045), brown = FibreAbsorptionPerRadius(0.12),
               blonde = FibreAbsorptionPerRadius(0.4);
  EXPECT_GT(dark, brown);
  EXPECT_GT(brown, blonde);
  EXPECT_NEAR(brown, 0.13, 0.01);  // pbrt's brown at 850 nm (sim/tof_depth.h)
  double last = 1.0;
  for (double sigma : {0.0, blonde, brown, dark, 1.0, 5.0}) {
    const double t = FibreTransmittance(sigma, 0.0);
    EXPECT_LT(t, last) << sigma;
    EXPECT_LT(FibreTransmittance(sigma, 0.8), t + 1e-9) << sigma;  // a longer, oblique chord
    last = t;
  }
  EXPECT_LT(FibreTransmittance(5.0, 0.0), 0.05);
}

// Three sparse layers of vertical fibres 0.8 m away, a wall 0.9 m away behind
// them, with the hair's 850 nm reflectance `ir`.
SceneGeometry CurtainBeforeWall(double ir, SceneOptions* options) {
  SceneGeometry g = Curtain(options);
  options->hair.albedo_variation = 0.0;
  options->hair.ir_reflectance = ir;
  SceneOptions unused;
  g.solids = Plane(0.9, 0.0, 0.5, &unused).solids;
  return g;
}

// The mean valid depth of `roi`, mm, and the valid share.
std::pair<double, double> MeanDepth(const DepthFrame& f, cv::Rect roi) {
  double sum = 0;
  int n = 0;
  for (int y = roi.y; y < roi.y + roi.height; ++y)
    for (int x = roi.x; x < roi.x + roi.width; ++x)
      if (const int d = f.depth_mm.at<uint16_t>(y, x); d > 0) sum += d, ++n;
  return {n > 0 ? sum / n : 0.0, static_cast<double>(n) / roi.area()};
}

TEST(TofDepth, FibreTransmissionMixesACurtainsDepthTowardTheWallBehindMoreForLightHair) {
  const cv::Rect roi(216, 172, 80, 80);  // inside the curtain
  double shift[2];
  for (int k = 0; k < 2; ++k) {
    const double ir = k == 0 ? 0.045 : 0.4;  // dark, blonde (scenes/*.json)
    SceneOptions options;
    const EmbreeScene scene(CurtainBeforeWall(ir, &options), options);
    DepthModelOptions off;
    DepthModelOptions on = off;
    on.fibre_transmission = kRecommendedFibreTransmission;
    const DepthFrame f_off = RenderDepth(scene, CentreView(), off, 3, roi);
    const DepthFrame f_on = RenderDepth(scene, CentreView(), on, 3, roi);
    // Off, the model is the opaque-fibre one: bit for bit whatever the passes.
    DepthModelOptions off_more = off;
    off_more.max_fibre_passes = 1;
    const DepthFrame f_off_more = RenderDepth(scene, CentreView(), off_more, 3, roi);
    EXPECT_EQ(cv::norm(f_off.depth_mm, f_off_more.depth_mm, cv::NORM_INF), 0);
    EXPECT_EQ(f_on.truth_depth_m.at<float>(200, 250), f_off.truth_depth_m.at<float>(200, 250));
    const auto [mean_off, valid_off] = MeanDepth(f_off, roi);
    const auto [mean_on, valid_on] = MeanDepth(f_on, roi);
    shift[k] = mean_on - mean_off;
    std::printf("[ info ] hair ir %.3f: curtain depth %.1f mm off, %.1f mm on (valid %.2f, %.2f)\n",
                ir, mean_off, mean_on, valid_off, valid_on);
    EXPECT_GT(valid_off, 0.5);
    EXPECT_GT(valid_on, 0.5);
    EXPECT_GT(mean_off, 800);
    EXPECT_LT(mean_on, 900);
  }
  EXPECT_GT(shift[0], 2.0);             // dark hair transmits some
  EXPECT_GT(shift[1], shift[0] + 5.0);  // light hair more
}

TEST(TofDepth, FibreTransmissionIsTheSameAtOneAndTwoThreads) {
  SceneOptions options;
  const EmbreeScene scene(CurtainBeforeWall(0.12, &options), options);
  DepthModelOptions on;
  on.fibre_transmission = kRecommendedFibreTransmission;
  const cv::Rect roi(216, 172, 80, 40);
  const int threads = ThreadCount();
  SetThreadCount(1);
  const DepthFrame one = RenderDepth(scene, CentreView(), on, 3, roi);
  SetThreadCount(2);
  const DepthFrame two = RenderDepth(scene, CentreView(), on, 3, roi);
  SetThreadCount(threads);
  EXPECT_EQ(one.rays, two.rays);
  EXPECT_EQ(cv::norm(one.depth_mm, two.depth_mm, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(one.ir, two.ir, cv::NORM_INF), 0);
}

// Pixels of `roi` whose depth lies strictly between lo and hi mm.
int PixelsBetween(const DepthFrame& f, cv::Rect roi, int lo_mm, int hi_mm) {
  int n = 0;
  for (int y = roi.y; y < roi.y + roi.height; ++y)
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      const int d = f.depth_mm.at<uint16_t>(y, x);
      if (d > lo_mm && d < hi_mm) ++n;
    }
  return n;
}

TEST(TofDepth, SilhouetteAgainstAWallMakesMixedPixelsNotAStep) {
  // A plane at 0.8 m covering the left half, a wall at 1.2 m returning about
  // as much light: pixels at the edge mix both and read in between (flying
  // pixels); libfreenect2's checks remove most of them.
  SceneOptions options;
  options.room.enabled = false;
  SceneGeometry g;
  SolidPart wall, front;
  wall.surface = Surface::kWall;
  wall.material.ir_reflectance = 0.8;
  front = wall;
  auto rect = [](SolidPart* p, float x0, float x1, float z) {
    p->mesh.vertices = {{x0, -2, z}, {x1, -2, z}, {x1, 2, z}, {x0, 2, z}};
    p->mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  };
  front.material.ir_reflectance = 0.3;
  rect(&wall, -5, 5, 1.2f);
  rect(&front, -5, 0.0f, 0.8f);
  g.solids = {wall, front};
  const EmbreeScene scene(std::move(g), options);
  DepthModelOptions depth;
  depth.edge_filter = false;
  depth.dealias_check = false;
  const cv::Rect roi(200, 100, 112, 200);
  const DepthFrame f = RenderDepth(scene, CentreView(), depth, 9, roi);
  const int between = PixelsBetween(f, roi, 830, 1170);
  std::printf("[ info ] edge: %d flying pixels unfiltered\n", between);
  EXPECT_GT(between, 50);  // up to one flying pixel per row along the edge
  // With the libfreenect2 checks on, most of them go.
  depth.edge_filter = true;
  depth.dealias_check = true;
  const DepthFrame h = RenderDepth(scene, CentreView(), depth, 9, roi);
  const int between_filtered = PixelsBetween(h, roi, 830, 1170);
  std::printf("[ info ] edge: %d flying pixels after the dealias check and edge filter\n",
              between_filtered);
  EXPECT_LT(between_filtered, between / 2);
}

// Pixels of a step 300 mm deep, 2.0 / 2.3 m away, between front + 30 and
// wall - 30 mm (flying), with the edge filter on and off; the wall returns
// `wall_ratio` times the front's amplitude.
struct FlyingCount {
  int unfiltered = 0, filtered = 0;
};
FlyingCount StepFlyingPixels(double front_reflectance, double wall_ratio) {
  SceneOptions options;
  options.room.enabled = false;
  SceneGeometry g;
  SolidPart wall, front;
  wall.surface = Surface::kWall;
  front = wall;
  front.material.ir_reflectance = front_reflectance;
  wall.material.ir_reflectance = wall_ratio * front_reflectance * (2.3 * 2.3) / (2.0 * 2.0);
  auto rect = [](SolidPart* p, float x0, float x1, float z) {
    p->mesh.vertices = {{x0, -5, z}, {x1, -5, z}, {x1, 5, z}, {x0, 5, z}};
    p->mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  };
  rect(&wall, -8, 8, 2.3f);
  rect(&front, -8, 0.0f, 2.0f);
  g.solids = {wall, front};
  const EmbreeScene scene(std::move(g), options);
  const cv::Rect roi(236, 100, 40, 220);
  FlyingCount count;
  for (const bool filter : {false, true}) {
    DepthModelOptions depth;
    depth.edge_filter = filter;
    const DepthFrame f = RenderDepth(scene, CentreView(), depth, 5, roi);
    (filter ? count.filtered : count.unfiltered) = PixelsBetween(f, roi, 2030, 2270);
  }
  return count;
}

TEST(TofDepth, TheEdgeFiltersAmplitudeTestIsRelativeToAtLeastLibfreenect2sFifty) {
  // libfreenect2 divides the 3x3 spread of the amplitude sum by the mean sum
  // but by no less than 50 (edge_ab_avg_min_value), in the units of its 3 / 10
  // dropout thresholds. A dim step whose two sides return the same amplitude
  // (sums ~18: the mixed pixels' dip spreads the sums by 5-10 % of their
  // mean but 2-4 % of 50) keeps its flying pixels; with the wall twice as bright
  // (spread ~15 % of 50) the filter removes most of them.
  const FlyingCount even = StepFlyingPixels(0.12, 1.0);
  const FlyingCount contrast = StepFlyingPixels(0.12, 2.0);
  std::printf("[ info ] flying pixels unfiltered / filtered: even %d / %d, contrast %d / %d\n",
              even.unfiltered, even.filtered, contrast.unfiltered, contrast.filtered);
  ASSERT_GT(even.unfiltered, 100);  // about one per row of the 220
  ASSERT_GT(contrast.unfiltered, 100);
  EXPECT_GT(even.filtered, 0.8 * even.unfiltered);
  EXPECT_LT(contrast.filtered, 0.3 * contrast.unfiltered);
}

}  // namespace
}  // namespace hairlab
