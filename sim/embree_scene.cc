#include "sim/embree_scene.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <string>

#include <embree3/rtcore.h>

#include "core/error.h"
#include "core/log.h"
#include "core/parallel.h"
#include "core/rng.h"

namespace hairlab {
namespace {

const char* EmbreeErrorName(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE: return "none";
    case RTC_ERROR_UNKNOWN: return "unknown error";
    case RTC_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION: return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY: return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU: return "unsupported CPU";
    case RTC_ERROR_CANCELLED: return "cancelled";
  }
  return "error";
}

// Embree reports errors through this callback (from any of its threads); the
// message is kept and thrown as hairlab::Error by the caller, since throwing
// through Embree's C frames is not safe.
std::mutex g_embree_error_mutex;
std::string g_embree_error;

void OnEmbreeError(void*, RTCError code, const char* message) {
  std::lock_guard<std::mutex> lock(g_embree_error_mutex);
  if (g_embree_error.empty())
    g_embree_error = StrCat("Embree: ", EmbreeErrorName(code), ": ", message ? message : "");
}

std::string TakeEmbreeError() {
  std::lock_guard<std::mutex> lock(g_embree_error_mutex);
  std::string message;
  message.swap(g_embree_error);
  return message;
}

void ThrowIfEmbreeError(RTCDevice device, const char* what) {
  const RTCError code = rtcGetDeviceError(device);
  std::string message = TakeEmbreeError();
  if (code != RTC_ERROR_NONE || !message.empty()) {
    if (message.empty()) message = StrCat("Embree: ", EmbreeErrorName(code));
    Fail(message, " (while ", what, ")");
  }
}

void AddRectangle(const Eigen::Vector3d& c, const Eigen::Vector3d& u, const Eigen::Vector3d& v,
                  TriangleMesh* mesh) {
  // Corners c +- u +- v; counter-clockwise seen from u x v.
  const int base = static_cast<int>(mesh->vertices.size());
  mesh->vertices.push_back((c - u - v).cast<float>());
  mesh->vertices.push_back((c + u - v).cast<float>());
  mesh->vertices.push_back((c + u + v).cast<float>());
  mesh->vertices.push_back((c - u + v).cast<float>());
  mesh->triangles.emplace_back(base, base + 1, base + 2);
  mesh->triangles.emplace_back(base, base + 2, base + 3);
}

Eigen::Vector3d Vec(const std::array<double, 3>& a) { return {a[0], a[1], a[2]}; }

// The closed room's side walls, front wall, ceiling and furniture
// (RoomOptions), each face turned toward the room's inside.
void AddClosedRoom(const RoomOptions& room, std::vector<SolidPart>* solids) {
  const WallOptions wall_defaults;
  auto part = [&](const SurfaceMaterial& m) {
    SolidPart p;
    p.surface = Surface::kWall;
    p.material = m;
    return p;
  };
  const double hx = room.half_width_m, y0 = room.floor_y_m, y1 = room.ceiling_y_m;
  const double z0 = room.front_z_m, z1 = room.back_z_m;
  const double cy = 0.5 * (y0 + y1), hy = 0.5 * (y1 - y0);
  const double cz = 0.5 * (z0 + z1), hz = 0.5 * (z1 - z0);
  // AddRectangle's corners are counter-clockwise seen from u x v, its normal.
  SolidPart walls = part(wall_defaults.material);
  AddRectangle({-hx, cy, cz}, {0, 0, -hz}, {0, hy, 0}, &walls.mesh);  // normal +x
  AddRectangle({hx, cy, cz}, {0, 0, hz}, {0, hy, 0}, &walls.mesh);    // normal -x
  AddRectangle({0, cy, z0}, {hx, 0, 0}, {0, hy, 0}, &walls.mesh);     // normal +z
  solids->push_back(std::move(walls));
  SolidPart ceiling = part(room.ceiling_material);
  AddRectangle({0, y1, cz}, {hx, 0, 0}, {0, 0, hz}, &ceiling.mesh);   // normal -y
  solids->push_back(std::move(ceiling));
  for (const BoxOptions& b : room.furniture) {
    SolidPart box = part(b.material);
    const Eigen::Matrix3d r =
        Eigen::AngleAxisd(b.yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
    const Eigen::Vector3d c = Vec(b.center_m);
    const Eigen::Vector3d ex = r.col(0) * (0.5 * b.size_m[0]);
    const Eigen::Vector3d ey = r.col(1) * (0.5 * b.size_m[1]);
    const Eigen::Vector3d ez = r.col(2) * (0.5 * b.size_m[2]);
    // Five faces, each outward (the bottom stands on the floor).
    AddRectangle(c + ex, -ez, ey, &box.mesh);  // +x: (-z) x y = +x
    AddRectangle(c - ex, ez, ey, &box.mesh);   // -x
    AddRectangle(c + ez, ex, ey, &box.mesh);   // +z
    AddRectangle(c - ez, -ex, ey, &box.mesh);  // -z
    AddRectangle(c + ey, ez, ex, &box.mesh);   // +y: z x x = +y
    solids->push_back(std::move(box));
  }
}

// A packet of up to 16 rays; lanes past n repeat ray 0 and are masked off.
void FillRayPacket16(int n, const Eigen::Vector3f* org, const Eigen::Vector3f* dir, float tnear,
                     RTCRayHit16* rh, int* valid) {
  for (int i = 0; i < 16; ++i) {
    const int j = i < n ? i : 0;
    valid[i] = i < n ? -1 : 0;
    rh->ray.org_x[i] = org[j].x();
    rh->ray.org_y[i] = org[j].y();
    rh->ray.org_z[i] = org[j].z();
    rh->ray.dir_x[i] = dir[j].x();
    rh->ray.dir_y[i] = dir[j].y();
    rh->ray.dir_z[i] = dir[j].z();
    rh->ray.tnear[i] = tnear;
    rh->ray.tfar[i] = 1e30f;
    rh->ray.time[i] = 0;
    rh->ray.mask[i] = ~0u;
    rh->ray.id[i] = i;
    rh->ray.flags[i] = 0;
    rh->hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
    rh->hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
  }
}

// The same for an occlusion packet (per-ray tfar).
void FillOcclusionPacket16(int n, const Eigen::Vector3f* org, const Eigen::Vector3f* dir,
                           float tnear, const float* tfar, RTCRay16* ray, int* valid) {
  for (int i = 0; i < 16; ++i) {
    const int j = i < n ? i : 0;
    valid[i] = i < n ? -1 : 0;
    ray->org_x[i] = org[j].x();
    ray->org_y[i] = org[j].y();
    ray->org_z[i] = org[j].z();
    ray->dir_x[i] = dir[j].x();
    ray->dir_y[i] = dir[j].y();
    ray->dir_z[i] = dir[j].z();
    ray->tnear[i] = tnear;
    ray->tfar[i] = tfar[j];
    ray->time[i] = 0;
    ray->mask[i] = ~0u;
    ray->id[i] = i;
    ray->flags[i] = 0;
  }
}

void FillRay1(const Eigen::Vector3f& org, const Eigen::Vector3f& dir, float tnear, float tfar,
              RTCRay* ray) {
  ray->org_x = org.x();
  ray->org_y = org.y();
  ray->org_z = org.z();
  ray->dir_x = dir.x();
  ray->dir_y = dir.y();
  ray->dir_z = dir.z();
  ray->tnear = tnear;
  ray->tfar = tfar;
  ray->time = 0;
  ray->mask = ~0u;
  ray->id = 0;
  ray->flags = 0;
}

}  // namespace

CameraRays::CameraRays(const CameraModel& camera, const Rigid3& world_from_camera)
    : camera_(camera), world_from_camera_(world_from_camera) {
  rotation_ = world_from_camera.rotation.cast<float>();
  origin_ = world_from_camera.translation.cast<float>();
  tw_ = camera.width + 2;
  th_ = camera.height + 2;
  table_.resize(static_cast<size_t>(tw_) * th_);
  // The undistortion of each table pixel, by Newton from the linear
  // extrapolation of its two left neighbours' solutions (its error is the
  // solutions' second difference, ~1e-5, so one step lands within ~1e-10 and
  // the second confirms: the table's cost was a twentieth of a depth render).
  // Stops at a step below 1e-9: with quadratic convergence the error is then
  // ~1e-18, far below the float the table keeps. CameraModel::Undistort where
  // the warm start does not converge quickly.
  const Distortion& d = camera.distortion;
  ParallelFor(0, th_, [&](int64_t y) {
    Eigen::Vector2d p(0, 0), prev(0, 0);
    bool warm = false, warm2 = false;
    for (int x = 0; x < tw_; ++x) {
      const Eigen::Vector2d target((x - 1 - camera.cx) / camera.fx,
                                   (static_cast<double>(y) - 1 - camera.cy) / camera.fy);
      const Eigen::Vector2d left = p;
      if (warm2) p = 2 * p - prev;
      prev = left;
      bool done = false;
      if (warm && !d.IsZero()) {
        for (int it = 0; it < 8 && !done; ++it) {
          const double px = p.x(), py = p.y();
          const double x2 = px * px, y2 = py * py, xy = px * py, r2 = x2 + y2;
          const double radial = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
          const double dradial = d.k1 + r2 * (2 * d.k2 + r2 * 3 * d.k3);
          const double fx = px * radial + 2 * d.p1 * xy + d.p2 * (r2 + 2 * x2) - target.x();
          const double fy = py * radial + d.p1 * (r2 + 2 * y2) + 2 * d.p2 * xy - target.y();
          const double j00 = radial + 2 * x2 * dradial + 2 * d.p1 * py + 6 * d.p2 * px;
          const double j01 = 2 * xy * dradial + 2 * d.p1 * px + 2 * d.p2 * py;
          const double j11 = radial + 2 * y2 * dradial + 6 * d.p1 * py + 2 * d.p2 * px;
          const double det = j00 * j11 - j01 * j01;
          if (!(std::abs(det) > 1e-300)) break;
          const Eigen::Vector2d step((j11 * fx - j01 * fy) / det, (-j01 * fx + j00 * fy) / det);
          p -= step;
          if (!p.allFinite()) break;
          done = step.norm() < 1e-9;
        }
        // Beyond a fold the warm start can converge on the outer preimage and
        // carry it along the row; that answer is not the undistortion.
        if (done && !camera.RadialMapIncreasesTo(p.norm())) done = false;
      }
      if (!done) p = camera.Undistort(target);
      warm2 = warm && p.allFinite();
      warm = p.allFinite();
      table_[static_cast<size_t>(y) * tw_ + x] = p.cast<float>();
    }
  });
}

bool CameraRays::Matches(const CameraModel& camera, const Rigid3& world_from_camera) const {
  const CameraModel& c = camera_;
  const Distortion &a = c.distortion, &b = camera.distortion;
  return c.width == camera.width && c.height == camera.height && c.fx == camera.fx &&
         c.fy == camera.fy && c.cx == camera.cx && c.cy == camera.cy && a.k1 == b.k1 &&
         a.k2 == b.k2 && a.k3 == b.k3 && a.p1 == b.p1 && a.p2 == b.p2 &&
         world_from_camera_.rotation == world_from_camera.rotation &&
         world_from_camera_.translation == world_from_camera.translation;
}

const CameraRays& CameraRays::SharedOrOwn(const std::shared_ptr<const CameraRays>& shared,
                                           const CameraModel& camera,
                                           const Rigid3& world_from_camera,
                                           std::optional<CameraRays>* own, const char* who) {
  if (!shared) return own->emplace(camera, world_from_camera);
  HAIRLAB_CHECK(shared->Matches(camera, world_from_camera), who,
                " is not the table of the view's camera and pose");
  return *shared;
}

__attribute__((target_clones("avx2", "default"))) void CameraRays::WorldDirections16(
    float x, float y, const float* ox, const float* oy, float* dir_x, float* dir_y,
    float* dir_z) const {
  alignas(64) float cam_x[16], cam_y[16];
  CameraRays16(x, y, ox, oy, cam_x, cam_y);
  const Eigen::Matrix3f& rot = rotation_;
  const float r00 = rot(0, 0), r01 = rot(0, 1), r02 = rot(0, 2);
  const float r10 = rot(1, 0), r11 = rot(1, 1), r12 = rot(1, 2);
  const float r20 = rot(2, 0), r21 = rot(2, 1), r22 = rot(2, 2);
  for (int i = 0; i < 16; ++i) {
    const float dx = r00 * cam_x[i] + r01 * cam_y[i] + r02;
    const float dy = r10 * cam_x[i] + r11 * cam_y[i] + r12;
    const float dz = r20 * cam_x[i] + r21 * cam_y[i] + r22;
    const float inv = 1.0f / std::sqrt(dx * dx + dy * dy + dz * dz);
    dir_x[i] = dx * inv;
    dir_y[i] = dy * inv;
    dir_z[i] = dz * inv;
  }
}

struct EmbreeScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  RTCScene solid_scene = nullptr;  // the solids alone
  unsigned hair_geom = RTC_INVALID_GEOMETRY_ID;
  std::vector<unsigned> solid_of_geom;  // geomID -> solid index (or -1)
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (solid_scene) rtcReleaseScene(solid_scene);
    if (device) rtcReleaseDevice(device);
  }
};

SceneGeometry MakeSceneGeometry(const SceneOptions& options, const TriangleMesh* head_mesh,
                                const HairModel* hair, int board_pose,
                                const TriangleMesh* body_mesh) {
  SceneGeometry g;
  g.fibre_radius_m = static_cast<float>(options.hair.fibre_radius_m);
  if (head_mesh != nullptr && head_mesh->NumTriangles() > 0) {
    SolidPart head;
    head.surface = Surface::kSkin;
    head.mesh = *head_mesh;
    head.material = options.skin;
    head.smooth_normals = true;
    g.solids.push_back(std::move(head));
  }
  if (body_mesh != nullptr && body_mesh->NumTriangles() > 0) {
    SolidPart body;
    body.surface = Surface::kSkin;  // a solid like the head, with the clothing material
    body.mesh = *body_mesh;
    body.material = options.clothing;
    body.smooth_normals = true;
    g.solids.push_back(std::move(body));
  }
  if (options.room.enabled) {
    for (const auto& w : options.room.walls) {
      SolidPart wall;
      wall.surface = Surface::kWall;
      wall.material = w.material;
      const Eigen::Vector3d n = Vec(w.normal).normalized();
      Eigen::Vector3d up(0, 1, 0);
      if (std::abs(n.dot(up)) > 0.99) up = Eigen::Vector3d(0, 0, 1);
      const Eigen::Vector3d v = (up - n * n.dot(up)).normalized();
      const Eigen::Vector3d u = v.cross(n);  // u x v = n
      AddRectangle(Vec(w.center_m), u * (0.5 * w.width_m), v * (0.5 * w.height_m), &wall.mesh);
      g.solids.push_back(std::move(wall));
    }
    if (options.room.floor) {
      SolidPart floor;
      floor.surface = Surface::kFloor;
      floor.material = options.room.floor_material;
      const double h = 0.5 * options.room.floor_size_m;
      AddRectangle({0, options.room.floor_y_m, 0}, {0, 0, h}, {h, 0, 0}, &floor.mesh);
      g.solids.push_back(std::move(floor));
    }
    if (options.room.closed) AddClosedRoom(options.room, &g.solids);
  }
  if (board_pose >= 0) {
    const BoardOptions& b = options.board;
    HAIRLAB_CHECK(board_pose < static_cast<int>(b.poses.size()), "board pose ", board_pose,
                  " out of range");
    SolidPart board;
    board.surface = Surface::kBoard;
    board.checkerboard = true;
    board.material = b.white;
    const Rigid3 world_from_board = BoardPoseTransform(b.poses[board_pose]);
    board.board_from_world = world_from_board.Inverse();
    const double hw = 0.5 * (b.inner_cols + 1) * b.square_m + b.margin_m;
    const double hh = 0.5 * (b.inner_rows + 1) * b.square_m + b.margin_m;
    const Eigen::Matrix3d& r = world_from_board.rotation;
    // The printed side faces +z of the board: the rectangle's u x v = z.
    AddRectangle(world_from_board.translation, r.col(0) * hw, r.col(1) * hh, &board.mesh);
    g.solids.push_back(std::move(board));
  }
  if (hair != nullptr && hair->NumStrands() > 0) {
    if (options.render.hair_segment_m > 0) {
      g.hair = ResampleByArcLength(*hair, options.render.hair_segment_m);
    } else {
      g.hair = *hair;
    }
    g.hair.radius.clear();
    g.hair.colors.clear();
    // ResampleByArcLength drops single-point strands: keep the map to true ids.
    g.strand_ids.clear();
    if (g.hair.NumStrands() == hair->NumStrands()) {
      for (int64_t i = 0; i < hair->NumStrands(); ++i)
        g.strand_ids.push_back(static_cast<int32_t>(i));
    } else {
      for (int64_t i = 0; i < hair->NumStrands(); ++i)
        if (hair->StrandSize(i) >= 2) g.strand_ids.push_back(static_cast<int32_t>(i));
      HAIRLAB_CHECK(static_cast<int64_t>(g.strand_ids.size()) == g.hair.NumStrands(),
                    "render strands do not match the true strands");
    }
  }
  return g;
}

EmbreeScene::EmbreeScene(SceneGeometry geometry, const SceneOptions& options)
    : geometry_(std::move(geometry)), options_(options), impl_(std::make_unique<Impl>()) {
  const auto start = std::chrono::steady_clock::now();
  TakeEmbreeError();
  impl_->device = rtcNewDevice(nullptr);
  if (impl_->device == nullptr) {
    std::string message = TakeEmbreeError();
    Fail(message.empty() ? "cannot create an Embree device" : message);
  }
  rtcSetDeviceErrorFunction(impl_->device, OnEmbreeError, nullptr);
  impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_MEDIUM);
  rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_ROBUST);

  // Solids go into the full scene and into a solids-only scene (a cheap first
  // occlusion test for visibility: a head or wall in the way settles it).
  impl_->solid_scene = rtcNewScene(impl_->device);
  rtcSetSceneBuildQuality(impl_->solid_scene, RTC_BUILD_QUALITY_MEDIUM);
  rtcSetSceneFlags(impl_->solid_scene, RTC_SCENE_FLAG_ROBUST);
  auto add_triangles = [&](RTCScene scene, const TriangleMesh& mesh) {
    RTCGeometry geom = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
        mesh.vertices.size()));
    ThrowIfEmbreeError(impl_->device, "allocating triangle vertices");
    for (size_t i = 0; i < mesh.vertices.size(); ++i)
      std::memcpy(v + 3 * i, mesh.vertices[i].data(), 3 * sizeof(float));
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
        mesh.triangles.size()));
    ThrowIfEmbreeError(impl_->device, "allocating triangle indices");
    for (size_t i = 0; i < mesh.triangles.size(); ++i)
      for (int k = 0; k < 3; ++k) idx[3 * i + k] = static_cast<unsigned>(mesh.triangles[i][k]);
    rtcCommitGeometry(geom);
    const unsigned id = rtcAttachGeometry(scene, geom);
    rtcReleaseGeometry(geom);
    return id;
  };
  vertex_normals_.resize(geometry_.solids.size());
  for (size_t s = 0; s < geometry_.solids.size(); ++s) {
    const SolidPart& part = geometry_.solids[s];
    if (part.mesh.NumTriangles() == 0) continue;
    part.mesh.Validate(StrCat("solid ", s));
    const unsigned id = add_triangles(impl_->scene, part.mesh);
    add_triangles(impl_->solid_scene, part.mesh);
    if (impl_->solid_of_geom.size() <= id) impl_->solid_of_geom.resize(id + 1, ~0u);
    impl_->solid_of_geom[id] = static_cast<unsigned>(s);
    if (part.smooth_normals) vertex_normals_[s] = part.mesh.VertexNormals();
  }
  solid_ir_.resize(geometry_.solids.size());
  for (size_t s = 0; s < geometry_.solids.size(); ++s)
    solid_ir_[s] = geometry_.solids[s].checkerboard
                       ? -1.0f
                       : static_cast<float>(geometry_.solids[s].material.ir_reflectance);

  // Per true strand albedo multiplier (strand texture), one stream per strand.
  int32_t max_id = -1;
  for (int32_t id : geometry_.strand_ids) max_id = std::max(max_id, id);
  strand_albedo_.assign(max_id + 1, 1.0f);
  const double var = options_.hair.albedo_variation;
  for (int32_t id = 0; id <= max_id; ++id) {
    Rng rng(options_.seed, {200, static_cast<uint64_t>(id)});
    strand_albedo_[id] = static_cast<float>(std::max(0.05, 1.0 + var * rng.Uniform(-1.0, 1.0)));
  }

  const HairModel& hair = geometry_.hair;
  if (hair.NumStrands() > 0) {
    hair.Validate("render strands");
    // Vertices: the strands one after another, a NaN vertex between two.
    const int64_t num_vertices = hair.NumPoints() + hair.NumStrands() - 1;
    HAIRLAB_CHECK(num_vertices < (int64_t{1} << 32), "too many hair points for Embree");
    const RTCGeometryType type = options.render.hair_curve == "round_linear"
                                     ? RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE
                                     : RTC_GEOMETRY_TYPE_FLAT_LINEAR_CURVE;
    RTCGeometry geom = rtcNewGeometry(impl_->device, type);
    auto* v = static_cast<float*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4,
                                kCurveStride * sizeof(float), static_cast<size_t>(num_vertices)));
    ThrowIfEmbreeError(impl_->device, "allocating curve vertices");
    const float nan = std::numeric_limits<float>::quiet_NaN();
    int64_t vi = 0;
    num_segments_ = 0;
    for (int64_t i = 0; i < hair.NumStrands(); ++i) {
      if (i > 0) {
        float* sep = v + kCurveStride * vi++;
        for (int c = 0; c < kCurveStride; ++c) sep[c] = nan;
      }
      const int32_t strand = geometry_.strand_ids[i];
      const float albedo = StrandAlbedoScale(strand);
      for (int64_t k = hair.offsets[i]; k < hair.offsets[i + 1]; ++k) {
        float* p = v + kCurveStride * vi++;
        p[0] = hair.points[k].x();
        p[1] = hair.points[k].y();
        p[2] = hair.points[k].z();
        p[3] = geometry_.fibre_radius_m;
        p[4] = albedo;
        std::memcpy(&p[5], &strand, sizeof(strand));
        p[6] = p[7] = 0;
      }
      num_segments_ += hair.offsets[i + 1] - hair.offsets[i] - 1;
    }
    curve_vertices_ = v;
    auto* idx = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT, sizeof(unsigned),
                                static_cast<size_t>(num_vertices - 1)));
    ThrowIfEmbreeError(impl_->device, "allocating curve indices");
    for (int64_t k = 0; k + 1 < num_vertices; ++k) idx[k] = static_cast<unsigned>(k);
    rtcCommitGeometry(geom);
    impl_->hair_geom = rtcAttachGeometry(impl_->scene, geom);
    rtcReleaseGeometry(geom);

  }
  rtcCommitScene(impl_->scene);
  rtcCommitScene(impl_->solid_scene);
  ThrowIfEmbreeError(impl_->device, "building the BVH");

  build_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

EmbreeScene::~EmbreeScene() = default;

void EmbreeScene::FillHit(unsigned geom, unsigned prim, float u, float v,
                          const Eigen::Vector3f& ng, float t, const Eigen::Vector3f& org,
                          const Eigen::Vector3f& dir, Hit* hit) const {
  *hit = Hit();
  if (geom == RTC_INVALID_GEOMETRY_ID) return;
  hit->t = t;
  hit->position = org + t * dir;
  if (geom == impl_->hair_geom) {
    hit->surface = Surface::kHair;
    // The segment's unit tangent from its two vertices (just read by Embree).
    const float* p = curve_vertices_ + static_cast<size_t>(kCurveStride) * prim;
    const Eigen::Vector3f d(p[kCurveStride] - p[0], p[kCurveStride + 1] - p[1],
                            p[kCurveStride + 2] - p[2]);
    const float len = d.norm();
    hit->tangent = len > 0 ? Eigen::Vector3f(d * (1.0f / len)) : Eigen::Vector3f::UnitX();
    std::memcpy(&hit->strand, &p[5], sizeof(int32_t));
    hit->albedo_scale = p[4];
    hit->normal = -dir;
    return;
  }
  const unsigned s = impl_->solid_of_geom[geom];
  const SolidPart& part = geometry_.solids[s];
  hit->surface = part.surface;
  hit->part = static_cast<int32_t>(s);
  Eigen::Vector3f n = ng;
  if (part.smooth_normals) {
    const Eigen::Vector3i& tri = part.mesh.triangles[prim];
    const auto& vn = vertex_normals_[s];
    const Eigen::Vector3f sn = (1 - u - v) * vn[tri[0]] + u * vn[tri[1]] + v * vn[tri[2]];
    if (sn.squaredNorm() > 1e-12f) n = sn;
  }
  n.normalize();
  if (!std::isfinite(n.x())) n = -dir;
  if (n.dot(dir) > 0) n = -n;
  hit->normal = n;
}

Hit EmbreeScene::Intersect(const Eigen::Vector3f& org, const Eigen::Vector3f& dir, float tnear,
                           float tfar) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  FillRay1(org, dir, tnear, tfar, &rh.ray);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &rh);
  Hit hit;
  FillHit(rh.hit.geomID, rh.hit.primID, rh.hit.u, rh.hit.v,
          Eigen::Vector3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z), rh.ray.tfar, org, dir, &hit);
  return hit;
}

bool EmbreeScene::IntersectDistance(const Eigen::Vector3f& org, const Eigen::Vector3f& dir,
                                    float* t) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  FillRay1(org, dir, 0.0f, 1e30f, &rh.ray);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &rh);
  *t = rh.ray.tfar;
  return rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
}

void EmbreeScene::Intersect16(int n, const Eigen::Vector3f* org, const Eigen::Vector3f* dir,
                              float tnear, Hit* hits) const {
  HAIRLAB_CHECK(n >= 0 && n <= 16, "Intersect16: n must be in [0, 16]");
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(64) RTCRayHit16 rh;
  alignas(64) int valid[16];
  FillRayPacket16(n, org, dir, tnear, &rh, valid);
  rtcIntersect16(valid, impl_->scene, &context, &rh);
  for (int i = 0; i < n; ++i)
    FillHit(rh.hit.geomID[i], rh.hit.primID[i], rh.hit.u[i], rh.hit.v[i],
            Eigen::Vector3f(rh.hit.Ng_x[i], rh.hit.Ng_y[i], rh.hit.Ng_z[i]), rh.ray.tfar[i],
            org[i], dir[i], &hits[i]);
}

namespace {

// The fields of a 16-ray packet that Embree never writes and that are the
// same for every lane of a pixel: one origin, tnear, time, mask, id, flags.
void FillPacketConstants16(const Eigen::Vector3f& org, float tnear, RTCRayHit16* packet) {
  RTCRayHit16& rh = *packet;
  for (int i = 0; i < 16; ++i) {
    rh.ray.org_x[i] = org.x();
    rh.ray.org_y[i] = org.y();
    rh.ray.org_z[i] = org.z();
    rh.ray.tnear[i] = tnear;
    rh.ray.time[i] = 0;
    rh.ray.mask[i] = ~0u;
    rh.ray.id[i] = i;
    rh.ray.flags[i] = 0;
  }
}

}  // namespace

// The packet fill and Embree call of the structure-of-arrays queries
// (`ray_hit` is an RTCRayHit16, 64-byte aligned): the fields Embree never
// writes (origin, tnear, time, mask, id, flags) here, then TraceFilled16.
void EmbreeScene::Trace16(int n, const Eigen::Vector3f& org, const float* dir_x,
                          const float* dir_y, const float* dir_z, float tnear,
                          void* ray_hit) const {
  HAIRLAB_CHECK(n >= 0 && n <= 16, "Intersect16: n must be in [0, 16]");
  FillPacketConstants16(org, tnear, static_cast<RTCRayHit16*>(ray_hit));
  TraceFilled16(n, org, dir_x, dir_y, dir_z, tnear, ray_hit);
}

// The rest of the fill (directions, tfar, hit ids) and the Embree call, on a
// packet whose other fields already hold org and tnear (a packet reused for
// many calls keeps them: Embree writes only tfar and the hit).
void EmbreeScene::TraceFilled16(int n, const Eigen::Vector3f& org, const float* dir_x,
                                const float* dir_y, const float* dir_z, float tnear,
                                void* ray_hit, const uint8_t* active) const {
  RTCRayHit16& rh = *static_cast<RTCRayHit16*>(ray_hit);
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(64) int valid[16];
  for (int i = 0; i < 16; ++i) {
    const int j = i < n ? i : 0;
    valid[i] = i < n && (active == nullptr || active[i] != 0) ? -1 : 0;
    rh.ray.dir_x[i] = dir_x[j];
    rh.ray.dir_y[i] = dir_y[j];
    rh.ray.dir_z[i] = dir_z[j];
    rh.ray.tfar[i] = 1e30f;
    rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
  }
  rtcIntersect16(valid, impl_->scene, &context, &rh);
}

void EmbreeScene::Intersect16(int n, const Eigen::Vector3f& org, const float* dir_x,
                              const float* dir_y, const float* dir_z, float tnear,
                              Hit* hits) const {
  alignas(64) RTCRayHit16 rh;
  Trace16(n, org, dir_x, dir_y, dir_z, tnear, &rh);
  for (int i = 0; i < n; ++i)
    FillHit(rh.hit.geomID[i], rh.hit.primID[i], rh.hit.u[i], rh.hit.v[i],
            Eigen::Vector3f(rh.hit.Ng_x[i], rh.hit.Ng_y[i], rh.hit.Ng_z[i]), rh.ray.tfar[i], org,
            Eigen::Vector3f(dir_x[i], dir_y[i], dir_z[i]), &hits[i]);
}

namespace {

// One thread's ray packet for IntersectReturns16, reused from call to call:
// its constant fields are refilled only when the origin or tnear changes.
struct ReusedPacket16 {
  alignas(64) RTCRayHit16 rh;
  Eigen::Vector3f org = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
  float tnear = std::numeric_limits<float>::quiet_NaN();
};
thread_local ReusedPacket16 reused_packet;

// The hair lanes' cosine (tangent . ray, tangent from the segment's vertex
// difference d) and IR reflectance (hair_ir x albedo scale, at most 1) for
// IntersectReturns16, in one loop over the lanes that vectorises (AVX2 too:
// the same IEEE operations as lane by lane, no FMA). Lanes with hair[i] = 0
// are left alone.
__attribute__((target_clones("avx2", "default"))) void HairLanes16(
    const float* dx, const float* dy, const float* dz, const float* albedo, const float* dir_x,
    const float* dir_y, const float* dir_z, float hair_ir, ReturnPacket16* out) {
  for (int i = 0; i < 16; ++i) {
    const float len = std::sqrt(dx[i] * dx[i] + dy[i] * dy[i] + dz[i] * dz[i]);
    const float dot = dx[i] * dir_x[i] + dy[i] * dir_y[i] + dz[i] * dir_z[i];
    const float cosine = len > 0 ? dot / (len > 0 ? len : 1.0f) : dir_x[i];
    const float ir = std::min(hair_ir * albedo[i], 1.0f);
    out->cosine[i] = out->hair[i] ? cosine : out->cosine[i];
    out->ir[i] = out->hair[i] ? ir : out->ir[i];
  }
}

}  // namespace

void EmbreeScene::IntersectReturns16(int n, const Eigen::Vector3f& org, const float* dir_x,
                                     const float* dir_y, const float* dir_z, float tnear,
                                     ReturnPacket16* out) const {
  HAIRLAB_CHECK(n >= 0 && n <= 16, "Intersect16: n must be in [0, 16]");
  ReusedPacket16& packet = reused_packet;
  RTCRayHit16& rh = packet.rh;
  if (!(packet.org == org) || !(packet.tnear == tnear)) {
    FillPacketConstants16(org, tnear, &rh);
    packet.org = org;
    packet.tnear = tnear;
  }
  TraceFilled16(n, org, dir_x, dir_y, dir_z, tnear, &rh);
  ReturnsFromHits16(n, org, dir_x, dir_y, dir_z, &rh, out);
}

void EmbreeScene::IntersectReturnsBeyond16(int n, const Eigen::Vector3f& org, const float* dir_x,
                                           const float* dir_y, const float* dir_z,
                                           const float* tnear, const uint8_t* active,
                                           ReturnPacket16* out) const {
  HAIRLAB_CHECK(n >= 0 && n <= 16, "IntersectReturnsBeyond16: n must be in [0, 16]");
  // Its own packet: the thread's reused packet keeps one tnear for all lanes.
  alignas(64) RTCRayHit16 rh;
  FillPacketConstants16(org, 0.0f, &rh);
  for (int i = 0; i < 16; ++i) rh.ray.tnear[i] = i < n ? tnear[i] : 0.0f;
  TraceFilled16(n, org, dir_x, dir_y, dir_z, 0.0f, &rh, active);
  ReturnsFromHits16(n, org, dir_x, dir_y, dir_z, &rh, out);
}

void EmbreeScene::ReturnsFromHits16(int n, const Eigen::Vector3f& org, const float* dir_x,
                                    const float* dir_y, const float* dir_z, const void* ray_hit,
                                    ReturnPacket16* out) const {
  const RTCRayHit16& rh = *static_cast<const RTCRayHit16*>(ray_hit);
  const float hair_ir = static_cast<float>(options_.hair.ir_reflectance);
  // Per lane: the distance, and for hair the segment's vertex difference and
  // albedo scale (from its two vertices, just read by Embree) for HairLanes16;
  // solids (the rarer, branchy case) complete here.
  alignas(64) float seg_x[16], seg_y[16], seg_z[16], albedo[16];
  for (int i = 0; i < 16; ++i) {
    out->t[i] = 0;
    out->cosine[i] = 0;
    out->ir[i] = 0;
    out->hair[i] = 0;
    seg_x[i] = seg_y[i] = seg_z[i] = 0;
    albedo[i] = 0;
    const unsigned geom = rh.hit.geomID[i];
    if (i >= n || geom == RTC_INVALID_GEOMETRY_ID) continue;
    const float t = rh.ray.tfar[i];
    out->t[i] = t;
    if (geom == impl_->hair_geom) {
      const float* p = curve_vertices_ + static_cast<size_t>(kCurveStride) * rh.hit.primID[i];
      seg_x[i] = p[kCurveStride] - p[0];
      seg_y[i] = p[kCurveStride + 1] - p[1];
      seg_z[i] = p[kCurveStride + 2] - p[2];
      albedo[i] = p[4];
      out->hair[i] = 1;
      continue;
    }
    // Solids: |cos| of the normal as FillHit makes it (interpolated for the
    // head), without the rest of the hit record.
    const unsigned s = impl_->solid_of_geom[geom];
    const SolidPart& part = geometry_.solids[s];
    const Eigen::Vector3f dir(dir_x[i], dir_y[i], dir_z[i]);
    Eigen::Vector3f nrm(rh.hit.Ng_x[i], rh.hit.Ng_y[i], rh.hit.Ng_z[i]);
    if (part.smooth_normals) {
      const Eigen::Vector3i& tri = part.mesh.triangles[rh.hit.primID[i]];
      const auto& vn = vertex_normals_[s];
      const float u = rh.hit.u[i], v = rh.hit.v[i];
      const Eigen::Vector3f sn = (1 - u - v) * vn[tri[0]] + u * vn[tri[1]] + v * vn[tri[2]];
      if (sn.squaredNorm() > 1e-12f) nrm = sn;
    }
    const float len = nrm.norm();
    out->cosine[i] = len > 0 && std::isfinite(len) ? std::abs(nrm.dot(dir)) / len : 1.0f;
    const float ir = solid_ir_[s];
    if (ir >= 0) {
      out->ir[i] = ir;
    } else {  // a checkerboard: the material depends on where the ray hit
      Hit hit;
      FillHit(geom, rh.hit.primID[i], rh.hit.u[i], rh.hit.v[i], nrm, t, org, dir, &hit);
      out->ir[i] = Material(hit).ir_reflectance;
    }
  }
  HairLanes16(seg_x, seg_y, seg_z, albedo, dir_x, dir_y, dir_z, hair_ir, out);
}

int EmbreeScene::TraceRaw16(int n, const Eigen::Vector3f* org, const Eigen::Vector3f* dir) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(64) RTCRayHit16 rh;
  alignas(64) int valid[16];
  FillRayPacket16(n, org, dir, 0.0f, &rh, valid);
  rtcIntersect16(valid, impl_->scene, &context, &rh);
  int hits = 0;
  for (int i = 0; i < n; ++i) hits += rh.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID;
  return hits;
}

bool EmbreeScene::Occluded(const Eigen::Vector3f& org, const Eigen::Vector3f& dir, float tnear,
                           float tfar) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray;
  FillRay1(org, dir, tnear, tfar, &ray);
  rtcOccluded1(impl_->scene, &context, &ray);
  return ray.tfar < 0;  // Embree sets tfar = -inf on a hit
}

void EmbreeScene::Occluded16(int n, const Eigen::Vector3f* org, const Eigen::Vector3f* dir,
                             float tnear, const float* tfar, bool* occluded) const {
  OccludedIn16(false, n, org, dir, tnear, tfar, occluded);
}

void EmbreeScene::SolidsOccluded16(int n, const Eigen::Vector3f* org, const Eigen::Vector3f* dir,
                                   float tnear, const float* tfar, bool* occluded) const {
  OccludedIn16(true, n, org, dir, tnear, tfar, occluded);
}

void EmbreeScene::OccludedIn16(bool solids_only, int n, const Eigen::Vector3f* org,
                               const Eigen::Vector3f* dir, float tnear, const float* tfar,
                               bool* occluded) const {
  HAIRLAB_CHECK(n >= 0 && n <= 16, "Occluded16: n must be in [0, 16]");
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  alignas(64) RTCRay16 ray;
  alignas(64) int valid[16];
  FillOcclusionPacket16(n, org, dir, tnear, tfar, &ray, valid);
  RTCScene target = solids_only ? impl_->solid_scene : impl_->scene;
  rtcOccluded16(valid, target, &context, &ray);
  for (int i = 0; i < n; ++i) occluded[i] = ray.tfar[i] < 0;
}

HitMaterial EmbreeScene::Material(const Hit& hit) const {
  HitMaterial m;
  if (hit.surface == Surface::kHair) {
    const auto& a = options_.hair.albedo_rgb;
    const float s = hit.albedo_scale;
    m.albedo = Eigen::Vector3f(a[0], a[1], a[2]) * s;
    m.albedo = m.albedo.cwiseMin(1.0f);
    m.ir_reflectance = static_cast<float>(std::min(1.0, options_.hair.ir_reflectance * s));
    return m;
  }
  if (hit.part < 0) return m;
  const SolidPart& part = geometry_.solids[hit.part];
  const SurfaceMaterial* mat = &part.material;
  if (part.checkerboard) {
    const BoardOptions& b = options_.board;
    const Eigen::Vector3d p = part.board_from_world * Eigen::Vector3d(hit.position.cast<double>());
    // Squares: (inner_cols + 1) x (inner_rows + 1), centred; the square at the
    // top-left (most negative x and y) is black, as on OpenCV's pattern image.
    const double x = p.x() / b.square_m + 0.5 * (b.inner_cols + 1);
    const double y = p.y() / b.square_m + 0.5 * (b.inner_rows + 1);
    if (x >= 0 && y >= 0 && x < b.inner_cols + 1 && y < b.inner_rows + 1) {
      const int ix = static_cast<int>(std::floor(x));
      const int iy = static_cast<int>(std::floor(y));
      if ((ix + iy) % 2 == 0) mat = &b.black;
    }
  }
  m.albedo = Eigen::Vector3f(mat->albedo_rgb[0], mat->albedo_rgb[1], mat->albedo_rgb[2]);
  m.ir_reflectance = static_cast<float>(mat->ir_reflectance);
  return m;
}

float EmbreeScene::IrReflectance(const Hit& hit) const {
  if (hit.surface == Surface::kHair)
    return static_cast<float>(std::min(1.0, options_.hair.ir_reflectance * hit.albedo_scale));
  return Material(hit).ir_reflectance;
}

float EmbreeScene::StrandAlbedoScale(int32_t strand) const {
  if (strand < 0 || strand >= static_cast<int32_t>(strand_albedo_.size())) return 1.0f;
  return strand_albedo_[strand];
}

}  // namespace hairlab
