#include "sim/scene.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>

#include "core/error.h"
#include "core/rng.h"

namespace hairlab {
namespace {

void CheckUnit(const char* name, double value) { CheckRange(name, value, 0.0, 1.0); }

void CheckRgb(const char* name, const std::array<double, 3>& rgb, double hi = 1.0) {
  for (double c : rgb)
    if (!(c >= 0 && c <= hi)) Fail(name, " components must be in [0, ", hi, "], got ", c);
}

Eigen::Vector3d Vec(const std::array<double, 3>& a) { return {a[0], a[1], a[2]}; }

constexpr double kDegToRad = M_PI / 180.0;

// A unit vector uniform on the sphere.
Eigen::Vector3d RandomDirection(Rng& rng) {
  const double z = rng.Uniform(-1.0, 1.0);
  const double phi = rng.Uniform(0.0, 2 * M_PI);
  const double s = std::sqrt(std::max(0.0, 1 - z * z));
  return {s * std::cos(phi), s * std::sin(phi), z};
}

// A camera as a calibration writes it: the focal length off by `focal` (relative,
// random sign), the principal point by `pp_px` in a random direction, and k1
// changed so that the image corner moves by `distortion_px` (random sign).
CameraModel CalibratedCamera(const CameraModel& truth, double focal, double pp_px,
                             double distortion_px, Rng& rng) {
  CameraModel c = truth;
  const double focal_sign = rng.Uniform(0.0, 1.0) < 0.5 ? -1.0 : 1.0;
  const double pp_angle = rng.Uniform(0.0, 2 * M_PI);
  const double k1_sign = rng.Uniform(0.0, 1.0) < 0.5 ? -1.0 : 1.0;
  c.fx *= 1 + focal_sign * focal;
  c.fy *= 1 + focal_sign * focal;
  c.cx += pp_px * std::cos(pp_angle);
  c.cy += pp_px * std::sin(pp_angle);
  // The corner's normalized radius r: d(pixel radius) = fx r^3 dk1.
  const double rx = std::max(truth.cx + 0.5, truth.width - 0.5 - truth.cx) / truth.fx;
  const double ry = std::max(truth.cy + 0.5, truth.height - 0.5 - truth.cy) / truth.fy;
  const double r = std::hypot(rx, ry);
  c.distortion.k1 += k1_sign * distortion_px / (truth.fx * r * r * r);
  return c;
}

}  // namespace

void SurfaceMaterial::Check() const {
  CheckRgb("albedo_rgb", albedo_rgb);
  CheckUnit("ir_reflectance", ir_reflectance);
}

void HairMaterial::Check() const {
  CheckRgb("albedo_rgb", albedo_rgb);
  CheckRange("albedo_variation", albedo_variation, 0.0, 1.0);
  CheckUnit("ir_reflectance", ir_reflectance);
  CheckRange("fibre_radius_m", fibre_radius_m, 1e-6, 0.01);
  CheckRange("highlight_shift_deg", highlight_shift_deg, -30.0, 30.0);
  CheckRange("highlight_width_deg", highlight_width_deg, 0.5, 45.0);
  CheckRange("primary_strength", primary_strength, 0.0, 10.0);
  CheckRgb("secondary_tint", secondary_tint);
  CheckRange("secondary_strength", secondary_strength, 0.0, 10.0);
}

void WallOptions::Check() const {
  if (Vec(normal).norm() < 1e-9) Fail("normal must be non-zero");
  CheckPositive("width_m", width_m);
  CheckPositive("height_m", height_m);
}

void BoxOptions::Check() const {
  for (double e : size_m)
    if (!(e > 0 && e < 100)) Fail("size_m components must be in (0, 100) metres, got ", e);
  CheckRange("yaw_deg", yaw_deg, -360.0, 360.0);
}

std::vector<BoxOptions> DefaultFurniture() {
  // {centre, size (x, y, z), yaw, {albedo, 850 nm reflectance}}; the default
  // floor is at y = -1.25, so a box of height h stands at y = -1.25 + h / 2.
  const SurfaceMaterial wood{{0.45, 0.32, 0.2}, 0.5};
  const SurfaceMaterial black_plastic{{0.02, 0.02, 0.02}, 0.04};
  const SurfaceMaterial dark_fabric{{0.05, 0.05, 0.06}, 0.06};
  return {
      {{0.85, -0.875, 0.65}, {0.9, 0.75, 0.6}, 0, wood},            // desk behind the head
      {{0.85, -0.33, 0.8}, {0.5, 0.3, 0.04}, 0, black_plastic},     // its monitor
      {{-1.4, -0.875, -0.9}, {0.75, 0.75, 0.75}, 0, dark_fabric},  // armchair (left's view)
      {{-1.62, -0.35, 0.45}, {0.35, 1.8, 0.8}, 0, wood},            // bookcase (left's view)
      {{1.55, -1.0, -0.3}, {0.45, 0.5, 1.4}, 0, wood},              // low cabinet (right's view)
      {{1.74, -0.42, -0.3}, {0.05, 0.5, 0.9}, 0, black_plastic},    // television on it
  };
}

void RoomOptions::Check() const {
  CheckPositive("floor_size_m", floor_size_m);
  if (closed) {
    CheckRange("half_width_m", half_width_m, 0.2, 50.0);
    if (!(front_z_m < back_z_m)) Fail("front_z_m must be below back_z_m, got ", front_z_m, " >= ", back_z_m);
    if (!(ceiling_y_m > floor_y_m)) Fail("ceiling_y_m must be above floor_y_m, got ", ceiling_y_m);
    if (2 * half_width_m > floor_size_m || std::max(-front_z_m, back_z_m) > 0.5 * floor_size_m)
      Fail("the closed room (half_width_m ", half_width_m, ", front_z_m ", front_z_m,
           ", back_z_m ", back_z_m, ") must fit on the floor of floor_size_m ", floor_size_m);
  }
  CheckRgb("background_rgb", background_rgb, 100.0);
}

void LightOptions::Check() const {
  CheckRgb("key_rgb", key_rgb, 1000.0);
  CheckRgb("ambient_rgb", ambient_rgb, 1000.0);
  CheckRange("key_radius_m", key_radius_m, 0.0, 10.0);
}

void SensorPlacement::Check() const {
  if (name.empty()) Fail("name must not be empty");
  for (char c : name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'))
      Fail("name '", name, "' may hold only letters, digits, '_' and '-' (it names a folder)");
  if ((Vec(eye_m) - Vec(target_m)).norm() < 1e-6) Fail("eye_m and target_m must differ");
  const Eigen::Vector3d forward = (Vec(target_m) - Vec(eye_m)).normalized();
  if (Vec(up).norm() < 1e-9 || Vec(up).normalized().cross(forward).norm() < 1e-3)
    Fail("up must be non-zero and not parallel to the viewing direction");
}

void RigOptions::Check() const {
  if (sensors.empty()) Fail("sensors must not be empty");
  if (sensors.size() > 8) Fail("at most 8 sensors (truth visibility holds 8 bits), got ", sensors.size());
  std::set<std::string> names;
  bool has_reference = false;
  for (const auto& s : sensors) {
    if (!names.insert(s.name).second) Fail("sensor name '", s.name, "' appears twice");
    has_reference = has_reference || s.name == reference;
  }
  if (!has_reference) Fail("reference '", reference, "' is not one of the sensors");
  CheckRange("sensor_count", sensor_count, 0, static_cast<int>(sensors.size()));
  if (distance_m != 0.0) CheckRange("distance_m", distance_m, 0.1, 18.75);
  CameraModel color = CameraModel::KinectV2Color();
  color.distortion = {color_distortion[0], color_distortion[1], color_distortion[2],
                      color_distortion[3], color_distortion[4]};
  color.Validate("color_distortion");
}

void DepthModelOptions::Check() const {
  CheckRange("sub_rays", sub_rays, 1, 256);
  CheckPositive("amplitude_gain", amplitude_gain);
  CheckRange("noise_scale", noise_scale, 0.0, 100.0);
  CheckRange("phasor_noise", phasor_noise, 0.0, 1e4);
  CheckRange("phase_jitter_rad", phase_jitter_rad, 0.0, 1.0);
  CheckRange("lateral_jitter_px", lateral_jitter_px, 0.0, 10.0);
  CheckRange("footprint_px", footprint_px, 0.1, 5.0);
  CheckRange("min_amplitude", min_amplitude, 0.0, 1e6);
  CheckRange("min_amplitude_sum", min_amplitude_sum, 0.0, 1e6);
  CheckRange("fibre_transmission", fibre_transmission, 0.0, 1.0);
  CheckRange("max_fibre_passes", max_fibre_passes, 1, 64);
  CheckRange("min_depth_m", min_depth_m, 0.0, 18.0);
  CheckRange("max_depth_m", max_depth_m, min_depth_m, 18.75);
  CheckPositive("ir_output_scale", ir_output_scale);
}

void ColorModelOptions::Check() const {
  CheckRange("samples_per_pixel", samples_per_pixel, 1, 1024);
  CheckRange("initial_samples", initial_samples, 1, samples_per_pixel);
  CheckRange("adaptive_threshold", adaptive_threshold, 0.0, 1.0);
  CheckPositive("exposure", exposure);
  CheckRange("noise_sigma", noise_sigma, 0.0, 1.0);
  CheckRange("shot_noise", shot_noise, 0.0, 1.0);
  CheckRange("jpeg_quality", jpeg_quality, 1, 100);
}

void TruthOptions::Check() const { CheckRange("visibility_tolerance_m", visibility_tolerance_m, 0.0, 0.1); }

void CalibrationErrorOptions::Check() const {
  CheckRange("rotation_error_deg", rotation_error_deg, 0.0, 45.0);
  CheckRange("translation_error_mm", translation_error_mm, 0.0, 1000.0);
  CheckRange("true_depth_offset_mm", true_depth_offset_mm, -200.0, 200.0);
  CheckRange("depth_offset_spread_mm", depth_offset_spread_mm, 0.0, 100.0);
  CheckRange("depth_offset_error_mm", depth_offset_error_mm, 0.0, 100.0);
  CheckRange("color_from_depth_rotation_error_deg", color_from_depth_rotation_error_deg, 0.0, 10.0);
  CheckRange("color_from_depth_translation_error_mm", color_from_depth_translation_error_mm, 0.0,
             100.0);
  CheckRange("focal_error", focal_error, 0.0, 0.1);
  CheckRange("principal_point_error_px", principal_point_error_px, 0.0, 50.0);
  CheckRange("distortion_error_px", distortion_error_px, 0.0, 20.0);
}

void BoardPose::Check() const {
  if ((Vec(center_m) - Vec(facing_m)).norm() < 1e-6) Fail("center_m and facing_m must differ");
}

void BoardOptions::Check() const {
  CheckRange("inner_cols", inner_cols, 2, 64);
  CheckRange("inner_rows", inner_rows, 2, 64);
  CheckRange("square_m", square_m, 0.001, 1.0);
  CheckRange("margin_m", margin_m, 0.0, 1.0);
  if (enabled && poses.empty()) Fail("poses must not be empty when the board is enabled");
}

void RenderGeometryOptions::Check() const {
  if (hair_curve != "flat_linear" && hair_curve != "round_linear")
    Fail("hair_curve must be flat_linear or round_linear, got '", hair_curve, "'");
  CheckRange("hair_segment_m", hair_segment_m, 0.0, 0.05);
}

void SceneOptions::Check() const {
  if (name.empty()) Fail("name must not be empty");
}

Scene LoadScene(const std::filesystem::path& path, const std::vector<std::string>& sets) {
  Scene scene;
  if (!std::filesystem::is_regular_file(path)) Fail("scene file ", path.string(), " does not exist");
  const Json json = ReadJsonFile(path);
  OptionsFromJson(json, &scene.options, path.string());
  for (const auto& s : sets) SetOption(&scene.options, s);
  try {
    CheckOptions(scene.options);
  } catch (const Error& e) {
    Fail(path.string(), ": ", e.what());
  }
  scene.base_dir = std::filesystem::absolute(path).parent_path();
  return scene;
}

Rigid3 BoardPoseTransform(const BoardPose& pose) {
  // The board's z axis points out of the printed side toward facing_m; its y
  // axis runs down the board (toward -world y where possible).
  const Eigen::Vector3d c = Vec(pose.center_m);
  const Eigen::Vector3d z = (Vec(pose.facing_m) - c).normalized();
  Eigen::Vector3d down(0, -1, 0);
  if (std::abs(z.dot(down)) > 0.99) down = Eigen::Vector3d(0, 0, 1);
  Eigen::Vector3d y = (down - z * z.dot(down)).normalized();
  Eigen::Vector3d x = y.cross(z);
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  const Eigen::Matrix3d roll =
      Eigen::AngleAxisd(pose.roll_deg * kDegToRad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Rigid3 t;
  t.rotation = r * roll;
  t.translation = c;
  return t;
}

std::vector<Eigen::Vector3d> BoardCorners(const BoardOptions& board) {
  std::vector<Eigen::Vector3d> corners;
  const double x0 = -0.5 * (board.inner_cols - 1) * board.square_m;
  const double y0 = -0.5 * (board.inner_rows - 1) * board.square_m;
  for (int r = 0; r < board.inner_rows; ++r)
    for (int c = 0; c < board.inner_cols; ++c)
      corners.emplace_back(x0 + c * board.square_m, y0 + r * board.square_m, 0.0);
  return corners;
}

std::vector<std::pair<int, SensorPlacement>> ActiveSensorPlacements(const RigOptions& rig) {
  const int n = static_cast<int>(rig.sensors.size());
  const int keep = rig.sensor_count > 0 ? std::min(rig.sensor_count, n) : n;
  std::vector<std::pair<int, SensorPlacement>> out;
  int others = 0;  // non-reference sensors kept so far
  for (int i = 0; i < n; ++i) {
    const bool is_reference = rig.sensors[i].name == rig.reference;
    if (!is_reference) {
      if (others >= keep - 1) continue;
      ++others;
    }
    SensorPlacement p = rig.sensors[i];
    if (rig.distance_m > 0) {
      const Eigen::Vector3d target = Vec(p.target_m);
      const Eigen::Vector3d eye = target + (Vec(p.eye_m) - target).normalized() * rig.distance_m;
      p.eye_m = {eye.x(), eye.y(), eye.z()};
    }
    out.emplace_back(i, std::move(p));
  }
  return out;
}

std::vector<SimSensor> BuildRig(const SceneOptions& options) {
  std::vector<SimSensor> rig;
  const auto& cal = options.calibration;
  Rigid3 color_from_depth = Rigid3::FromAxisAngle(
      Vec(options.rig.color_from_depth_rotation_deg) * kDegToRad,
      Vec(options.rig.color_from_depth_translation_m));
  for (const auto& [i, p] : ActiveSensorPlacements(options.rig)) {
    SimSensor s;
    s.index = i;
    Sensor& t = s.truth;
    t.name = p.name;
    t.depth_camera = CameraModel::KinectV2Depth();
    t.color_camera = CameraModel::KinectV2Color();
    const auto& cd = options.rig.color_distortion;
    t.color_camera.distortion = {cd[0], cd[1], cd[2], cd[3], cd[4]};
    t.color_from_depth = color_from_depth;
    t.world_from_depth = Rigid3::CameraLookAt(Vec(p.eye_m), Vec(p.target_m), Vec(p.up)).Inverse();
    // Streams: 100 = calibration, per sensor index.
    Rng rng(options.seed, {100, static_cast<uint64_t>(i)});
    s.true_offset_mm =
        cal.true_depth_offset_mm + rng.Uniform(-1.0, 1.0) * cal.depth_offset_spread_mm;
    t.depth_offset_mm = -s.true_offset_mm;
    s.written = t;
    if (p.name != options.rig.reference) {
      const Eigen::Vector3d axis = RandomDirection(rng);
      const Eigen::Vector3d dir = RandomDirection(rng);
      const Rigid3 error = Rigid3::FromAxisAngle(axis * cal.rotation_error_deg * kDegToRad,
                                                 dir * cal.translation_error_mm * 1e-3);
      s.written.world_from_depth = t.world_from_depth * error;
    } else {
      // Consume the same draws so other streams never depend on which is the reference.
      RandomDirection(rng);
      RandomDirection(rng);
    }
    s.written.depth_offset_mm = -s.true_offset_mm + rng.Normal() * cal.depth_offset_error_mm;
    // Streams: 101 = intrinsics and color_from_depth errors, per sensor index
    // (a stream of their own: the errors above stay as they were without them).
    Rng irng(options.seed, {101, static_cast<uint64_t>(i)});
    const Eigen::Vector3d cfd_axis = RandomDirection(irng);
    const Eigen::Vector3d cfd_dir = RandomDirection(irng);
    // On the depth side, as the pose errors: the rotation and translation
    // distances to the truth are exactly the configured values.
    s.written.color_from_depth =
        t.color_from_depth *
        Rigid3::FromAxisAngle(cfd_axis * cal.color_from_depth_rotation_error_deg * kDegToRad,
                              cfd_dir * cal.color_from_depth_translation_error_mm * 1e-3);
    s.written.depth_camera = CalibratedCamera(t.depth_camera, cal.focal_error,
                                              cal.principal_point_error_px, cal.distortion_error_px, irng);
    s.written.color_camera = CalibratedCamera(t.color_camera, cal.focal_error,
                                              cal.principal_point_error_px, cal.distortion_error_px, irng);
    rig.push_back(std::move(s));
  }
  return rig;
}

}  // namespace hairlab
