#include "core/camera.h"

#include <cmath>
#include <limits>
#include <optional>

#include "core/error.h"
#include "core/parallel.h"

namespace hairlab {

namespace {

// Distorted radius of the farthest image edge midpoint, in normalized units.
// The model must be invertible (monotone) up to here; see Validate().
double EdgeRadius(const CameraModel& c) {
  const double dx = std::max(c.cx + 0.5, c.width - 0.5 - c.cx) / c.fx;
  const double dy = std::max(c.cy + 0.5, c.height - 0.5 - c.cy) / c.fy;
  return std::max(dx, dy);
}

// The radial map r -> r (1 + k1 r^2 + k2 r^4 + k3 r^6).
double RadialMap(const Distortion& d, double r) {
  const double r2 = r * r;
  return r * (1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3)));
}

// The smallest undistorted radius where the radial map stops increasing, and
// the distorted radius it reaches there; fold_r is +inf when the map
// increases out to a radius of 1000 (89.9 degrees off axis).
struct RadialFold {
  double fold_r = std::numeric_limits<double>::infinity();
  double max_distorted_r = std::numeric_limits<double>::infinity();
};

// Bisection on the exact test CameraModel::RadialMapIncreasesTo, which holds
// on [0, fold) and fails beyond.
RadialFold FindRadialFold(const CameraModel& c) {
  RadialFold out;
  if (c.RadialMapIncreasesTo(1e3)) return out;
  double lo = 0, hi = 1;
  while (c.RadialMapIncreasesTo(hi)) {
    lo = hi;
    hi *= 2;
  }
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (c.RadialMapIncreasesTo(mid) ? lo : hi) = mid;
  }
  out.fold_r = lo;
  out.max_distorted_r = RadialMap(c.distortion, lo);
  return out;
}

void CheckFinite(double v, const std::string& where, const char* name) {
  HAIRLAB_CHECK(std::isfinite(v), where, ".", name, " must be finite, got ", v);
}

}  // namespace

CameraModel CameraModel::KinectV2Depth() {
  // First device of libfreenect2 GitHub thread 41 (docs/references.md).
  CameraModel c;
  c.width = 512;
  c.height = 424;
  c.fx = c.fy = 368.10;
  c.cx = 261.70;
  c.cy = 202.52;
  c.distortion = {0.0841, -0.2716, 0.0, 0.0, 0.1019};
  return c;
}

CameraModel CameraModel::KinectV2Color() {
  CameraModel c;
  c.width = 1920;
  c.height = 1080;
  c.fx = c.fy = 1081.37;
  c.cx = 959.5;
  c.cy = 539.5;
  return c;
}

Eigen::Vector2d CameraModel::Distort(const Eigen::Vector2d& n) const {
  const Distortion& d = distortion;
  const double x = n.x(), y = n.y();
  const double x2 = x * x, y2 = y * y, xy = x * y, r2 = x2 + y2;
  const double radial = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  return {x * radial + 2 * d.p1 * xy + d.p2 * (r2 + 2 * x2),
          y * radial + d.p1 * (r2 + 2 * y2) + 2 * d.p2 * xy};
}

Eigen::Vector2d CameraModel::Undistort(const Eigen::Vector2d& target) const {
  if (distortion.IsZero()) return target;
  const Distortion& d = distortion;
  // Newton on the 2x2 Jacobian from `p`; the answer when it converges onto
  // the inner branch (the radial map increasing up to it).
  auto newton = [&](Eigen::Vector2d p) -> std::optional<Eigen::Vector2d> {
    constexpr int kMaxIterations = 50;
    for (int it = 0; it < kMaxIterations; ++it) {
      const double x = p.x(), y = p.y();
      const double x2 = x * x, y2 = y * y, xy = x * y, r2 = x2 + y2;
      const double radial = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
      const double dradial = d.k1 + r2 * (2 * d.k2 + r2 * 3 * d.k3);  // d radial / d r2
      const Eigen::Vector2d f(x * radial + 2 * d.p1 * xy + d.p2 * (r2 + 2 * x2) - target.x(),
                              y * radial + d.p1 * (r2 + 2 * y2) + 2 * d.p2 * xy - target.y());
      const double j00 = radial + 2 * x2 * dradial + 2 * d.p1 * y + 6 * d.p2 * x;
      const double j01 = 2 * xy * dradial + 2 * d.p1 * x + 2 * d.p2 * y;
      const double j10 = 2 * xy * dradial + 2 * d.p1 * x + 2 * d.p2 * y;
      const double j11 = radial + 2 * y2 * dradial + 6 * d.p1 * y + 2 * d.p2 * x;
      const double det = j00 * j11 - j01 * j10;
      if (!(std::abs(det) > 1e-300)) break;
      const Eigen::Vector2d step((j11 * f.x() - j01 * f.y()) / det,
                                 (-j10 * f.x() + j00 * f.y()) / det);
      p -= step;
      if (!p.allFinite()) break;
      if (step.norm() < 1e-12) break;
    }
    if (p.allFinite() && (Distort(p) - target).norm() < 1e-10 && RadialMapIncreasesTo(p.norm()))
      return p;
    return std::nullopt;
  };
  // The radial-only inverse guess: Newton then converges in 3-5 steps inside
  // the image.
  Eigen::Vector2d guess = target;
  {
    const double r2 = guess.squaredNorm();
    const double radial = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
    if (radial > 0.1) guess /= radial;
  }
  if (const auto p = newton(guess)) return *p;

  const double tn = target.norm();
  if (!(tn > 0)) return target;
  const RadialFold fold = FindRadialFold(*this);
  if (std::isfinite(fold.fold_r) && fold.max_distorted_r < tn) {
    // No inverse: the target lies beyond the radius where the model folds
    // (fitted calibrations often do so in the image corners, where the board
    // never was; Validate() accepts a fold beyond the edge midpoints). Return
    // the point at the fold radius in the target's direction, the nearest the
    // model can reach.
    return target * (fold.fold_r / tn);
  }
  // Near a fold the radial guess can lead Newton onto the outer branch: the
  // radius whose radial image is |target| on the inner branch (bisection
  // below the fold) is a guess close enough for Newton to stay inside.
  double lo = 0, hi = std::isfinite(fold.fold_r) ? fold.fold_r : tn;
  while (!std::isfinite(fold.fold_r) && RadialMap(d, hi) < tn && hi < 1e6) hi *= 2;  // monotone
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (RadialMap(d, mid) < tn ? lo : hi) = mid;
  }
  if (const auto p = newton(target * (lo / tn))) return *p;
  // The tangential terms put the target just beyond the fold in its direction
  // though the radial map reaches it: the fold point, as above.
  return target * ((std::isfinite(fold.fold_r) ? fold.fold_r : lo) / tn);
}

bool CameraModel::RadialMapIncreasesTo(double r) const {
  // The slope is g(s) = 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3 in s = r^2, with
  // g(0) = 1: it stays positive on [0, s] when it is positive at s and at the
  // critical points of g inside (the roots of g'(s) = 3 k1 + 10 k2 s + 21 k3 s^2).
  const Distortion& d = distortion;
  const double s = r * r;
  auto slope = [&](double t) { return 1 + t * (3 * d.k1 + t * (5 * d.k2 + t * 7 * d.k3)); };
  if (!(slope(s) > 0)) return false;
  const double a = 21 * d.k3, b = 10 * d.k2, c = 3 * d.k1;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  double critical[2] = {nan, nan};
  if (a == 0) {
    if (b != 0) critical[0] = -c / b;
  } else if (const double disc = b * b - 4 * a * c; disc >= 0) {
    critical[0] = (-b - std::sqrt(disc)) / (2 * a);
    critical[1] = (-b + std::sqrt(disc)) / (2 * a);
  }
  for (double t : critical)
    if (t > 0 && t < s && !(slope(t) > 0)) return false;
  return true;
}

Eigen::Vector2d CameraModel::Project(const Eigen::Vector3d& pc) const {
  if (!(pc.z() > 0)) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return {nan, nan};
  }
  const Eigen::Vector2d dn = Distort(Eigen::Vector2d(pc.x() / pc.z(), pc.y() / pc.z()));
  return {fx * dn.x() + cx, fy * dn.y() + cy};
}

Eigen::Vector3d CameraModel::PixelToRay(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d n = Undistort(Eigen::Vector2d((pixel.x() - cx) / fx, (pixel.y() - cy) / fy));
  return {n.x(), n.y(), 1.0};
}

std::vector<Eigen::Vector3f> CameraModel::PixelRays() const {
  std::vector<Eigen::Vector3f> rays(static_cast<size_t>(width) * height);
  ParallelForRange(0, height, 8, [&](int64_t y0, int64_t y1) {
    for (int64_t y = y0; y < y1; ++y) {
      for (int x = 0; x < width; ++x) {
        rays[y * width + x] = PixelToRay(Eigen::Vector2d(x, static_cast<double>(y))).cast<float>();
      }
    }
  });
  return rays;
}

std::vector<double> CameraModel::DistCoeffs() const {
  return {distortion.k1, distortion.k2, distortion.p1, distortion.p2, distortion.k3};
}

void CameraModel::Validate(const std::string& where) const {
  HAIRLAB_CHECK(width > 0 && width <= 65536, where, ".width must be in [1, 65536], got ", width);
  HAIRLAB_CHECK(height > 0 && height <= 65536, where, ".height must be in [1, 65536], got ",
                height);
  CheckFinite(fx, where, "fx");
  CheckFinite(fy, where, "fy");
  CheckFinite(cx, where, "cx");
  CheckFinite(cy, where, "cy");
  HAIRLAB_CHECK(fx > 0, where, ".fx must be positive, got ", fx);
  HAIRLAB_CHECK(fy > 0, where, ".fy must be positive, got ", fy);
  // A principal point a quarter image outside is not a Kinect; it is a unit or
  // convention mix-up (e.g. cx in normalized units).
  HAIRLAB_CHECK(cx >= -0.25 * width && cx <= 1.25 * width, where, ".cx must lie within the image (width ",
                width, "), got ", cx);
  HAIRLAB_CHECK(cy >= -0.25 * height && cy <= 1.25 * height, where,
                ".cy must lie within the image (height ", height, "), got ", cy);
  const Distortion& d = distortion;
  CheckFinite(d.k1, where, "distortion.k1");
  CheckFinite(d.k2, where, "distortion.k2");
  CheckFinite(d.p1, where, "distortion.p1");
  CheckFinite(d.p2, where, "distortion.p2");
  CheckFinite(d.k3, where, "distortion.k3");
  HAIRLAB_CHECK(std::abs(d.p1) < 0.1 && std::abs(d.p2) < 0.1, where,
                ".distortion: tangential terms must be below 0.1, got p1 ", d.p1, " p2 ", d.p2);
  // The radial map r -> r (1 + k1 r^2 + k2 r^4 + k3 r^6) must increase over
  // the image, or two rays share a pixel and Undistort has no answer. The
  // requirement is up to the farthest edge midpoint, not the corners: both
  // checkerboard calibrations of the real iai_kinect2 capture fold just
  // inside the corners (IR at distorted radius 0.804 vs corner 0.914; color
  // 0.945 vs 1.055), where no board was ever seen. Corner pixels beyond a
  // fold undistort to the fold radius (see Undistort).
  const double edge = EdgeRadius(*this);
  const RadialFold fold = FindRadialFold(*this);
  HAIRLAB_CHECK(!(fold.max_distorted_r < edge), where,
                ".distortion folds inside the image: the radial map stops increasing at "
                "normalized radius ", fold.fold_r, " (distorted ", fold.max_distorted_r,
                ") before the image edge at distorted radius ", edge, " (k1 ", d.k1, " k2 ", d.k2,
                " k3 ", d.k3, ")");
}

Json CameraToJson(const CameraModel& c) {
  Json j = Json::object();
  j["width"] = c.width;
  j["height"] = c.height;
  j["fx"] = c.fx;
  j["fy"] = c.fy;
  j["cx"] = c.cx;
  j["cy"] = c.cy;
  j["distortion"] = {{"k1", c.distortion.k1},
                     {"k2", c.distortion.k2},
                     {"p1", c.distortion.p1},
                     {"p2", c.distortion.p2},
                     {"k3", c.distortion.k3}};
  return j;
}

namespace {

double NumberField(const Json& j, const char* key, const std::string& where) {
  auto it = j.find(key);
  HAIRLAB_CHECK(it != j.end(), where, ".", key, " is missing");
  // JSON has no NaN: a NaN written by nlohmann becomes null.
  HAIRLAB_CHECK(it->is_number(), where, ".", key, " must be a finite number, got ", it->dump());
  return it->get<double>();
}

void CheckKeys(const Json& j, std::initializer_list<const char*> keys, const std::string& where) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = false;
    std::string valid;
    for (const char* k : keys) {
      known = known || it.key() == k;
      valid += valid.empty() ? k : StrCat(", ", k);
    }
    HAIRLAB_CHECK(known, where, ": unknown key '", it.key(), "' (valid: ", valid, ")");
  }
}

}  // namespace

CameraModel CameraFromJson(const Json& j, const std::string& where) {
  HAIRLAB_CHECK(j.is_object(), where, " must be an object, got ", j.dump());
  CheckKeys(j, {"width", "height", "fx", "fy", "cx", "cy", "distortion"}, where);
  CameraModel c;
  for (const char* key : {"width", "height"}) {
    auto it = j.find(key);
    HAIRLAB_CHECK(it != j.end(), where, ".", key, " is missing");
    HAIRLAB_CHECK(it->is_number_integer(), where, ".", key, " must be an integer, got ", it->dump());
    const int64_t v = it->get<int64_t>();
    HAIRLAB_CHECK(v > 0 && v <= 65536, where, ".", key, " must be in [1, 65536], got ", v);
    (std::string(key) == "width" ? c.width : c.height) = static_cast<int>(v);
  }
  c.fx = NumberField(j, "fx", where);
  c.fy = NumberField(j, "fy", where);
  c.cx = NumberField(j, "cx", where);
  c.cy = NumberField(j, "cy", where);
  auto it = j.find("distortion");
  if (it != j.end()) {
    const std::string dwhere = where + ".distortion";
    HAIRLAB_CHECK(it->is_object(), dwhere, " must be an object, got ", it->dump());
    CheckKeys(*it, {"k1", "k2", "p1", "p2", "k3"}, dwhere);
    c.distortion.k1 = NumberField(*it, "k1", dwhere);
    c.distortion.k2 = NumberField(*it, "k2", dwhere);
    c.distortion.p1 = NumberField(*it, "p1", dwhere);
    c.distortion.p2 = NumberField(*it, "p2", dwhere);
    c.distortion.k3 = NumberField(*it, "k3", dwhere);
  }
  c.Validate(where);
  return c;
}

}  // namespace hairlab
