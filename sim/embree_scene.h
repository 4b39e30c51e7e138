// The renderable scene: one Embree BVH over everything a sensor can see,
// built once per scene and shared by all sensors and all render passes (depth,
// color, truth, visibility). Hair strands become Embree linear curves of the
// physical fibre radius ("flat_linear" ray-facing ribbons by default: the
// fastest type measured, docs/references.md and bench_sim_render; shading uses the
// tangent only, so a ribbon loses nothing); the head, walls, floor and the
// checkerboard become triangles. Embree errors go through
// rtcSetDeviceErrorFunction into hairlab::Error.
//
// Queries are thread-safe (const); each returns the first hit along a ray with
// what shading needs: the surface kind, its material, the geometric (or
// interpolated, for the head) normal, the fibre tangent and strand index.
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "core/hair.h"
#include "sim/mesh.h"
#include "sim/scene.h"

namespace hairlab {

enum class Surface : uint8_t { kNone = 0, kHair = 1, kSkin = 2, kWall = 3, kFloor = 4, kBoard = 5 };

// A triangle part with one material (or a checkerboard texture).
struct SolidPart {
  Surface surface = Surface::kWall;
  TriangleMesh mesh;
  SurfaceMaterial material;
  bool smooth_normals = false;  // interpolate vertex normals (the head)
  bool checkerboard = false;    // texture from `board` in the board frame
  Rigid3 board_from_world;
};

struct SceneGeometry {
  std::vector<SolidPart> solids;
  HairModel hair;                   // render strands (may be resampled truth)
  std::vector<int32_t> strand_ids;  // per render strand: index of the true strand
  float fibre_radius_m = 40e-6f;
};

struct Hit {
  Surface surface = Surface::kNone;
  float t = 0;                       // distance along the unit ray, metres
  Eigen::Vector3f position = Eigen::Vector3f::Zero();
  Eigen::Vector3f normal = Eigen::Vector3f::UnitZ();   // solids: unit, facing the ray origin
  Eigen::Vector3f tangent = Eigen::Vector3f::UnitX();  // hair: unit fibre tangent (root to tip)
  int32_t strand = -1;               // hair: true strand index
  int32_t part = -1;                 // solids: index into SceneGeometry::solids
  float albedo_scale = 1;            // hair: StrandAlbedoScale(strand)
  bool Valid() const { return surface != Surface::kNone; }
};

// Up to 16 hits in structure-of-arrays form, with what the ToF model reads of
// each (EmbreeScene::IntersectReturns16): lane-wise loops over them vectorise.
struct ReturnPacket16 {
  alignas(64) float t[16];        // distance along the unit ray; 0 = no hit
  alignas(64) float cosine[16];   // hair: fibre tangent . ray; solids: |normal . ray|
  alignas(64) float ir[16];       // IR reflectance of the hit's material
  alignas(64) uint8_t hair[16];   // 1 = a hair fibre, 0 = a solid or no hit
};

// Material look-ups at a hit.
struct HitMaterial {
  Eigen::Vector3f albedo = Eigen::Vector3f::Zero();
  float ir_reflectance = 0;
};

class EmbreeScene {
 public:
  // Builds the BVH. `hair_curve`: "flat_linear" or "round_linear".
  EmbreeScene(SceneGeometry geometry, const SceneOptions& options);
  ~EmbreeScene();
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;

  // First hit along org + t * dir (dir unit), t in (tnear, tfar).
  Hit Intersect(const Eigen::Vector3f& org, const Eigen::Vector3f& dir, float tnear = 0.0f,
                float tfar = 1e30f) const;
  // Whether org + t * dir (t > 0) hits anything, and the first hit's t: the
  // same Embree call as Intersect without the hit record (the depth truth).
  bool IntersectDistance(const Eigen::Vector3f& org, const Eigen::Vector3f& dir, float* t) const;
  // Up to 16 rays at once (Embree ray packets); hits[i] for i < n.
  void Intersect16(int n, const Eigen::Vector3f* org, const Eigen::Vector3f* dir, float tnear,
                   Hit* hits) const;
  // The same for up to 16 rays from one origin with the directions in
  // structure-of-arrays form (dir_x[i], dir_y[i], dir_z[i]), as Embree reads
  // them: the renders' hot loops compute directions lane-wise (vectorised) and
  // the packet fill becomes a copy. The same Embree call as above.
  void Intersect16(int n, const Eigen::Vector3f& org, const float* dir_x, const float* dir_y,
                   const float* dir_z, float tnear, Hit* hits) const;
  // The same call, for the depth model: each lane's distance, cosine and IR
  // reflectance only (no Hit record: no position, strand or normal stored).
  void IntersectReturns16(int n, const Eigen::Vector3f& org, const float* dir_x,
                          const float* dir_y, const float* dir_z, float tnear,
                          ReturnPacket16* returns) const;
  // The same for the lanes with active[i] != 0, each from its own tnear[i]
  // (the depth model's sub-rays continuing past a fibre they crossed); the
  // other lanes return no hit.
  void IntersectReturnsBeyond16(int n, const Eigen::Vector3f& org, const float* dir_x,
                                const float* dir_y, const float* dir_z, const float* tnear,
                                const uint8_t* active, ReturnPacket16* returns) const;
  // Whether anything lies along the segment (tnear, tfar).
  bool Occluded(const Eigen::Vector3f& org, const Eigen::Vector3f& dir, float tnear,
                float tfar) const;
  void Occluded16(int n, const Eigen::Vector3f* org, const Eigen::Vector3f* dir, float tnear,
                  const float* tfar, bool* occluded) const;
  // The same against the solids alone (no hair): cheap, and where it finds an
  // occluder the full scene would too.
  void SolidsOccluded16(int n, const Eigen::Vector3f* org, const Eigen::Vector3f* dir, float tnear,
                        const float* tfar, bool* occluded) const;

  // Closest-hit traversal only (no hit record): the raw Embree throughput the
  // benchmark compares the renders with. Returns how many of the n rays hit.
  int TraceRaw16(int n, const Eigen::Vector3f* org, const Eigen::Vector3f* dir) const;

  HitMaterial Material(const Hit& hit) const;
  // Material(hit).ir_reflectance alone (the depth render needs no albedo).
  float IrReflectance(const Hit& hit) const;
  // Per true strand, the albedo multiplier (strand texture): 1 +- variation.
  float StrandAlbedoScale(int32_t strand) const;

  const SceneGeometry& geometry() const { return geometry_; }
  const SceneOptions& options() const { return options_; }
  int64_t num_curve_segments() const { return num_segments_; }
  double build_seconds() const { return build_seconds_; }

 private:
  struct Impl;
  void OccludedIn16(bool solids_only, int n, const Eigen::Vector3f* org,
                    const Eigen::Vector3f* dir, float tnear, const float* tfar,
                    bool* occluded) const;
  void Trace16(int n, const Eigen::Vector3f& org, const float* dir_x, const float* dir_y,
               const float* dir_z, float tnear, void* ray_hit) const;
  // active (optional): only the lanes i < n with active[i] != 0 are traced.
  void TraceFilled16(int n, const Eigen::Vector3f& org, const float* dir_x, const float* dir_y,
                     const float* dir_z, float tnear, void* ray_hit,
                     const uint8_t* active = nullptr) const;
  // IntersectReturns16's read of a traced packet (`ray_hit`, an RTCRayHit16).
  void ReturnsFromHits16(int n, const Eigen::Vector3f& org, const float* dir_x,
                         const float* dir_y, const float* dir_z, const void* ray_hit,
                         ReturnPacket16* returns) const;
  void FillHit(unsigned geom, unsigned prim, float u, float v, const Eigen::Vector3f& ng, float t,
               const Eigen::Vector3f& org, const Eigen::Vector3f& dir, Hit* hit) const;

  SceneGeometry geometry_;
  SceneOptions options_;
  std::unique_ptr<Impl> impl_;
  // The curve vertices live in Embree's buffer at a stride of 8 floats: x, y,
  // z, radius (what Embree reads), then the vertex's strand albedo scale and
  // true strand id (its bits), so a hit reads what it needs from the two
  // vertices Embree has just loaded (no other cache line). Strands are laid
  // out one after another with one NaN vertex between them, and the index
  // buffer lists every vertex pair: pairs touching a NaN vertex are invalid
  // and left out of the BVH by Embree, so a segment's primID is its first
  // vertex's index.
  static constexpr int kCurveStride = 8;
  const float* curve_vertices_ = nullptr;
  std::vector<std::vector<Eigen::Vector3f>> vertex_normals_;  // per solid (smooth ones)
  std::vector<float> strand_albedo_;      // per true strand
  std::vector<float> solid_ir_;           // per solid: IR reflectance (-1: a checkerboard)
  int64_t num_segments_ = 0;
  double build_seconds_ = 0;
};

// Rays of a camera through its distortion, tabulated at pixel centres (with a
// one-pixel border) and bilinearly interpolated at sub-pixel positions: the
// Newton undistortion per sample would cost more than the ray itself. The
// interpolation error is far below a hundredth of a pixel for Kinect lenses.
class CameraRays {
 public:
  CameraRays(const CameraModel& camera, const Rigid3& world_from_camera);
  // Whether this is the table of `camera` at `world_from_camera` (exact
  // comparison of every parameter): a shared table must be the view's own.
  bool Matches(const CameraModel& camera, const Rigid3& world_from_camera) const;
  // A render's table: `shared` when given (it must match; else an Error
  // naming `who`, e.g. "RenderDepth: DepthView::rays"), otherwise one built
  // into *own for this call.
  static const CameraRays& SharedOrOwn(const std::shared_ptr<const CameraRays>& shared,
                                       const CameraModel& camera, const Rigid3& world_from_camera,
                                       std::optional<CameraRays>* own, const char* who);
  const CameraModel& camera() const { return camera_; }
  const Rigid3& world_from_camera() const { return world_from_camera_; }
  Eigen::Vector3f origin() const { return origin_; }
  // Camera-frame ray (z = 1) through pixel position (x, y). Inline: the
  // renders call it once per sample.
  Eigen::Vector3f CameraRay(float x, float y) const {
    const float gx = std::clamp(x + 1.0f, 0.0f, tw_ - 1.001f);
    const float gy = std::clamp(y + 1.0f, 0.0f, th_ - 1.001f);
    const int ix = static_cast<int>(gx);
    const int iy = static_cast<int>(gy);
    const float fx = gx - ix, fy = gy - iy;
    const Eigen::Vector2f* row0 = &table_[static_cast<size_t>(iy) * tw_ + ix];
    const Eigen::Vector2f* row1 = row0 + tw_;
    const Eigen::Vector2f p = (1 - fy) * ((1 - fx) * row0[0] + fx * row0[1]) +
                              fy * ((1 - fx) * row1[0] + fx * row1[1]);
    return {p.x(), p.y(), 1.0f};
  }
  // CameraRay at (x + ox[i], y + oy[i]) for the 16 lanes i, offsets within
  // one pixel's footprint (|ox|, |oy| <= 0.5): the same values, lane-wise. A
  // footprint spans at most 2 x 2 table cells, so the 3 x 3 table entries
  // around it are loaded once and each lane selects its cell (no gather: the
  // loop vectorises). Writes the normalized ray (cx[i], cy[i], 1).
  void CameraRays16(float x, float y, const float* ox, const float* oy, float* cx,
                    float* cy) const {
    alignas(64) float gx[16], gy[16];
    alignas(64) int ix[16], iy[16];
    int ix0 = 1 << 30, iy0 = 1 << 30;
    for (int i = 0; i < 16; ++i) {
      gx[i] = std::clamp((x + ox[i]) + 1.0f, 0.0f, tw_ - 1.001f);
      gy[i] = std::clamp((y + oy[i]) + 1.0f, 0.0f, th_ - 1.001f);
      ix[i] = static_cast<int>(gx[i]);
      iy[i] = static_cast<int>(gy[i]);
      ix0 = std::min(ix0, ix[i]);
      iy0 = std::min(iy0, iy[i]);
    }
    float ax[3][3], ay[3][3];  // [row][column] from (ix0, iy0)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        const Eigen::Vector2f& e = table_[static_cast<size_t>(std::min(iy0 + r, th_ - 1)) * tw_ +
                                          std::min(ix0 + c, tw_ - 1)];
        ax[r][c] = e.x();
        ay[r][c] = e.y();
      }
    for (int i = 0; i < 16; ++i) {
      const bool right = ix[i] > ix0, down = iy[i] > iy0;
      const float fx = gx[i] - ix[i], fy = gy[i] - iy[i];
      // The lane's two table rows (3 columns each), then its two columns.
      const float a0 = down ? ax[1][0] : ax[0][0], a1 = down ? ax[1][1] : ax[0][1],
                  a2 = down ? ax[1][2] : ax[0][2];
      const float b0 = down ? ax[2][0] : ax[1][0], b1 = down ? ax[2][1] : ax[1][1],
                  b2 = down ? ax[2][2] : ax[1][2];
      const float c0 = down ? ay[1][0] : ay[0][0], c1 = down ? ay[1][1] : ay[0][1],
                  c2 = down ? ay[1][2] : ay[0][2];
      const float d0 = down ? ay[2][0] : ay[1][0], d1 = down ? ay[2][1] : ay[1][1],
                  d2 = down ? ay[2][2] : ay[1][2];
      const float x00 = right ? a1 : a0, x01 = right ? a2 : a1;
      const float x10 = right ? b1 : b0, x11 = right ? b2 : b1;
      const float y00 = right ? c1 : c0, y01 = right ? c2 : c1;
      const float y10 = right ? d1 : d0, y11 = right ? d2 : d1;
      cx[i] = (1 - fy) * ((1 - fx) * x00 + fx * x01) + fy * ((1 - fx) * x10 + fx * x11);
      cy[i] = (1 - fy) * ((1 - fx) * y00 + fx * y01) + fy * ((1 - fx) * y10 + fx * y11);
    }
  }
  // The unit world directions at (x + ox[i], y + oy[i]) for the 16 lanes (the
  // footprint of CameraRays16), one division per ray as WorldDirection.
  // Lane-wise; compiled for AVX2 too where the CPU has it (the same IEEE
  // operations on wider registers, no FMA: identical results).
  void WorldDirections16(float x, float y, const float* ox, const float* oy, float* dir_x,
                         float* dir_y, float* dir_z) const;
  // Unit world direction through pixel position (x, y).
  Eigen::Vector3f WorldDirection(float x, float y) const {
    const Eigen::Vector3f d = rotation_ * CameraRay(x, y);
    return d * (1.0f / d.norm());  // one division, not three (d is never zero: z = 1)
  }
  const Eigen::Matrix3f& rotation() const { return rotation_; }

 private:
  CameraModel camera_;
  Rigid3 world_from_camera_;
  Eigen::Matrix3f rotation_;
  Eigen::Vector3f origin_;
  int tw_ = 0, th_ = 0;  // table size: (width + 2) x (height + 2)
  std::vector<Eigen::Vector2f> table_;  // normalized (x, y) of each ray
};

// The geometry of a scene: the head mesh (when given, skin), the body mesh
// (when given and not empty, clothing), the hair (true strands, resampled at
// options.render.hair_segment_m when that is > 0), the room, and the board at
// options.board.poses[board_pose] (board_pose < 0: none).
SceneGeometry MakeSceneGeometry(const SceneOptions& options, const TriangleMesh* head_mesh,
                                const HairModel* hair, int board_pose,
                                const TriangleMesh* body_mesh = nullptr);

}  // namespace hairlab
