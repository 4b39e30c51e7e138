// The simulated head: a closed triangle mesh for rendering, a signed distance
// for collision queries, and the scalp (where hair roots may be placed). Issue 3,
// "heads"; the paper captures real heads, so this is the synthetic stand-in.
//
// World frame (the simulator's, see the brief): metres, +y up (gravity along -y),
// the face looks toward +z, x to the head's left (so x, y, z is right-handed).
// The procedural head is an adult's: the cranium centre is at (0, 0.03, -0.01),
// the top of the head at y = +0.12, the chin at about y = -0.11, the neck a capped
// cylinder down to y = -0.30 (cut there, closed by a cap). Its shape is an analytic
// SDF (cranium ellipsoid, face/jaw ellipsoid, nose, ears and neck, joined by
// smooth minimums), meshed by marching tetrahedra at `mesh_voxel_m` (~48k
// triangles at the default 6 mm), vertices then projected onto the zero level. A mesh-file head is
// placed by
//   world = translation + R_xyz(rotation) * (mesh_scale * metres_per_unit * file)
// and gets its SDF from a MeshDistanceField (voxel grid, `sdf_voxel_m`).
//
// The scalp is the part of the head surface above a hairline. The hairline height
// is interpolated (cosine in the azimuth around the vertical axis through the
// cranium centre) between its value at the forehead (azimuth 0, +z), above the
// ears (+-90 deg) and at the nape (180 deg), each given as a distance below the
// top of the head, so the same defaults work for any mesh head of adult size.
// Roots are sampled area-uniformly on the mesh triangles (rejection below the
// hairline) and projected onto the SDF's zero level.
//
// Body (`body`, off by default so older scene files render as before): real
// captures show shoulders and clothes. The procedural head then gets
// shoulders and a torso, a rounded box (shoulder_width_m across, chest_depth_m
// deep, its top shoulder_drop_m below the top of the head, its rounded edges
// the shoulders' slope) joined to the neck by a smooth union; it is part of
// the signed distance, so hair drapes over the shoulders. Its surface (the
// triangles nearer the torso than the head and neck) is body_mesh(), rendered
// with the scene's clothing material. A mesh bust instead hands its
// triangles whose centroid lies more than clothing_below_m under the top of
// the head to body_mesh() (clothing), the rest stays skin.
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/options.h"
#include "core/rng.h"
#include "sim/mesh.h"

namespace hairlab {

struct HeadOptions {
  std::string mesh_file;         // empty: the procedural head and neck
  std::string mesh_units = "m";  // m, cm, mm (core/units.h)
  std::array<double, 3> mesh_translation_m{0, 0, 0};
  std::array<double, 3> mesh_rotation_deg{0, 0, 0};  // XYZ Euler: R = Rz * Ry * Rx
  double mesh_scale = 1.0;
  double sdf_voxel_m = 0.003;  // mesh heads: SDF grid spacing ("a few mm", issue 3)

  // Procedural head; adult anthropometry (head breadth ~15.5 cm, length ~19.5 cm,
  // vertex-to-chin ~23 cm, neck circumference ~36 cm).
  double cranium_width_m = 0.155;  // x extent of the cranium ellipsoid
  double cranium_depth_m = 0.195;  // z extent
  double cranium_height_m = 0.18;  // y extent (top at y = 0.03 + height / 2)
  double face_width_m = 0.12;      // jaw/face ellipsoid, x extent
  double face_depth_m = 0.14;      // z extent
  double face_height_m = 0.15;     // y extent (chin at its bottom)
  double neck_radius_m = 0.055;
  double neck_bottom_y_m = -0.30;  // the neck is cut (and capped) here
  bool nose = true;
  bool ears = true;
  double blend_m = 0.02;        // smooth-union radius between the parts
  double mesh_voxel_m = 0.006;  // marching-tetrahedra grid spacing (~50k triangles)

  // Body: shoulders and torso (procedural) or clothing below a height (mesh busts).
  bool body = false;
  double shoulder_width_m = 0.40;   // biacromial breadth plus the arms' tops (adults ~0.36-0.41)
  double chest_depth_m = 0.22;      // front to back of the upper chest
  double shoulder_drop_m = 0.31;    // top of the shoulders below the top of the head (vertex to acromion ~0.30)
  double torso_bottom_y_m = -0.70;  // the torso is cut (closed) here, below every sensor's view
  double clothing_below_m = 0.27;   // mesh busts: clothing this far below the top of the head (the collar)

  // Hairline, metres below the top of the head (any head).
  double hairline_front_m = 0.065;  // forehead
  double hairline_side_m = 0.095;   // temples, above the ears
  double hairline_back_m = 0.15;    // nape

  template <class V>
  void Fields(V& v) {
    v("mesh_file", mesh_file, "head mesh (.obj or .ply); empty: the procedural head");
    v("mesh_units", mesh_units, "unit of the mesh file: m, cm or mm");
    v("mesh_translation_m", mesh_translation_m, "mesh head: translation after rotation, metres");
    v("mesh_rotation_deg", mesh_rotation_deg, "mesh head: XYZ Euler rotation, degrees");
    v("mesh_scale", mesh_scale, "mesh head: extra scale applied before rotation");
    v("sdf_voxel_m", sdf_voxel_m, "mesh head: signed-distance grid spacing, metres");
    v("cranium_width_m", cranium_width_m, "procedural: cranium breadth (x), metres");
    v("cranium_depth_m", cranium_depth_m, "procedural: cranium length (z), metres");
    v("cranium_height_m", cranium_height_m, "procedural: cranium ellipsoid height (y), metres");
    v("face_width_m", face_width_m, "procedural: face/jaw breadth, metres");
    v("face_depth_m", face_depth_m, "procedural: face/jaw depth, metres");
    v("face_height_m", face_height_m, "procedural: face/jaw height, metres");
    v("neck_radius_m", neck_radius_m, "procedural: neck radius, metres");
    v("neck_bottom_y_m", neck_bottom_y_m, "procedural: y of the neck's bottom cap, metres");
    v("nose", nose, "procedural: add a nose");
    v("ears", ears, "procedural: add ears");
    v("blend_m", blend_m, "procedural: smooth-union radius between parts, metres");
    v("mesh_voxel_m", mesh_voxel_m, "procedural: meshing grid spacing, metres");
    v("body", body, "add the body: shoulders and torso (procedural), clothing (mesh busts)");
    v("shoulder_width_m", shoulder_width_m, "procedural body: shoulder width, metres");
    v("chest_depth_m", chest_depth_m, "procedural body: chest depth, metres");
    v("shoulder_drop_m", shoulder_drop_m, "procedural body: shoulders' top below the head's top, m");
    v("torso_bottom_y_m", torso_bottom_y_m, "procedural body: y where the torso is cut, metres");
    v("clothing_below_m", clothing_below_m, "mesh busts: clothing below this depth under the top, m");
    v("hairline_front_m", hairline_front_m, "hairline at the forehead, metres below the top");
    v("hairline_side_m", hairline_side_m, "hairline above the ears, metres below the top");
    v("hairline_back_m", hairline_back_m, "hairline at the nape, metres below the top");
  }
  void Check() const;
};

// Rotation of XYZ Euler angles in degrees: R = Rz * Ry * Rx (x applied first).
Eigen::Matrix3d EulerXyzDegrees(const std::array<double, 3>& angles_deg);
// world = translation + R_xyz(rotation) * (scale * p): how mesh heads and external
// strand files are placed (scale includes the file unit).
struct Placement {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1.0;
  Eigen::Vector3f operator*(const Eigen::Vector3f& p) const {
    return (rotation * (scale * p.cast<double>()) + translation).cast<float>();
  }
};
Placement MakePlacement(const std::array<double, 3>& translation_m,
                        const std::array<double, 3>& rotation_deg, double scale);

// A point of the scalp with its unit outward normal.
struct ScalpPoint {
  Eigen::Vector3f position = Eigen::Vector3f::Zero();
  Eigen::Vector3f normal = Eigen::Vector3f::UnitY();
};

class Head {
 public:
  static Head Build(const HeadOptions& options, const std::filesystem::path& base_dir);

  const HeadOptions& options() const { return options_; }
  bool procedural() const { return procedural_; }
  // For rendering: head + neck, closed for the procedural head.
  const TriangleMesh& mesh() const { return mesh_; }
  // The clothed body (empty unless options().body): rendered with the clothing material.
  const TriangleMesh& body_mesh() const { return body_mesh_; }
  float SignedDistance(const Eigen::Vector3f& p) const;      // metres, negative inside
  Eigen::Vector3f Gradient(const Eigen::Vector3f& p) const;  // unit outward normal direction
  // Moves p along the gradient until SignedDistance(p) >= clearance (a few
  // Newton steps); returns p unchanged when it already is.
  Eigen::Vector3f PushOut(const Eigen::Vector3f& p, float clearance) const;

  // The scalp.
  double ScalpArea() const { return scalp_area_; }  // m^2
  // Whether a point (on or near the surface) is above the hairline.
  bool AboveHairline(const Eigen::Vector3f& p) const;
  // Area-uniform on the scalp; the position lies on the SDF's zero level.
  ScalpPoint SampleScalp(Rng& rng) const;
  // Triangles of mesh() with any part above the hairline (the sampling support).
  const std::vector<int32_t>& scalp_triangles() const { return scalp_triangles_; }
  // Landmarks in the world frame: the cranium centre (the hairline's azimuth and
  // the combing field are taken around its vertical axis) and the top of the head.
  const Eigen::Vector3f& cranium_centre() const { return cranium_centre_; }
  float top_y() const { return top_y_; }
  // Azimuth around the vertical axis through cranium_centre(): 0 toward +z (the
  // face), +pi/2 toward +x, +-pi at the back.
  float Azimuth(const Eigen::Vector3f& p) const;
  // y of the hairline at an azimuth.
  float HairlineY(float azimuth) const;

  std::string BriefReport() const;

 private:
  float ProceduralSdf(const Eigen::Vector3f& p) const;
  float HeadAndNeckSdf(const Eigen::Vector3f& p) const;
  float TorsoSdf(const Eigen::Vector3f& p) const;
  // Moves the triangles whose centroid `clothed` accepts from mesh_ to body_mesh_.
  void SplitBody(const std::function<bool(const Eigen::Vector3f&)>& clothed);
  // The procedural head's parts, precomputed from the options.
  struct Ellipsoid {
    Eigen::Vector3f centre = Eigen::Vector3f::Zero();
    Eigen::Vector3f inv_r = Eigen::Vector3f::Ones();   // 1 / radii
    Eigen::Vector3f inv_r2 = Eigen::Vector3f::Ones();  // 1 / radii^2
    float max_r = 0;
    void Set(const Eigen::Vector3f& c, const Eigen::Vector3f& r);
    float Sdf(const Eigen::Vector3f& p) const;  // p relative to the centre
  };
  Ellipsoid cranium_, face_, nose_, ear_;
  float face_half_height_ = 0;

  HeadOptions options_;
  bool procedural_ = true;
  TriangleMesh mesh_;
  TriangleMesh body_mesh_;
  MeshDistanceField field_;
  std::vector<int32_t> scalp_triangles_;
  std::vector<double> scalp_cdf_;  // cumulative area over scalp_triangles_
  double scalp_area_ = 0;          // area above the hairline (estimated by sampling)
  Eigen::Vector3f cranium_centre_ = Eigen::Vector3f(0, 0.03f, -0.01f);
  float top_y_ = 0.12f;
};

}  // namespace hairlab
