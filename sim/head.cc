#include "sim/head.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <unordered_map>

#include "core/error.h"
#include "core/parallel.h"
#include "core/units.h"

namespace hairlab {

namespace {

constexpr float kPi = std::numbers::pi_v<float>;

// Polynomial smooth minimum (radius k): equals min(a, b) when |a - b| >= k.
float SmoothMin(float a, float b, float k) {
  if (k <= 0) return std::min(a, b);
  const float h = std::max(k - std::abs(a - b), 0.0f) / k;
  return std::min(a, b) - h * h * k * 0.25f;
}

// Vertical capped cylinder centred at (cx, ., cz), from y0 to y1.
float CylinderSdf(const Eigen::Vector3f& p, float cx, float cz, float radius, float y0, float y1) {
  const float dx = p.x() - cx, dz = p.z() - cz;
  const float dr = std::sqrt(dx * dx + dz * dz) - radius;
  const float mid = 0.5f * (y0 + y1), half = 0.5f * (y1 - y0);
  const float dy = std::abs(p.y() - mid) - half;
  const float ox = std::max(dr, 0.0f), oy = std::max(dy, 0.0f);
  const float outside = std::sqrt(ox * ox + oy * oy);
  return outside + std::min(std::max(dr, dy), 0.0f);
}

float SmoothStep(float e0, float e1, float x) {
  const float t = std::clamp((x - e0) / (e1 - e0), 0.0f, 1.0f);
  return t * t * (3 - 2 * t);
}

// Marching tetrahedra (6 Kuhn tetrahedra per cube, conforming across cubes)
// over a grid of SDF samples; vertices shared through their grid edge.
TriangleMesh MarchingTetrahedra(const std::function<float(const Eigen::Vector3f&)>& sdf,
                                const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, float h) {
  Eigen::Vector3i n;
  for (int k = 0; k < 3; ++k) n[k] = static_cast<int>(std::ceil((hi[k] - lo[k]) / h)) + 1;
  const int64_t total = static_cast<int64_t>(n.x()) * n.y() * n.z();
  auto index = [&](int x, int y, int z) {
    return (static_cast<int64_t>(z) * n.y() + y) * n.x() + x;
  };
  auto pos = [&](int64_t i) {
    const int x = static_cast<int>(i % n.x());
    const int y = static_cast<int>((i / n.x()) % n.y());
    const int z = static_cast<int>(i / (static_cast<int64_t>(n.x()) * n.y()));
    return Eigen::Vector3f(lo + Eigen::Vector3f(x, y, z) * h);
  };
  std::vector<float> values(total);
  ParallelFor(0, n.z(), [&](int64_t z) {
    for (int y = 0; y < n.y(); ++y)
      for (int x = 0; x < n.x(); ++x) {
        const int64_t i = index(x, y, static_cast<int>(z));
        values[i] = sdf(pos(i));
      }
  });

  TriangleMesh mesh;
  std::unordered_map<uint64_t, int> edge_vertex;
  auto vertex_on = [&](int64_t a, int64_t b) {
    if (a > b) std::swap(a, b);
    const uint64_t key = static_cast<uint64_t>(a) * static_cast<uint64_t>(total) + b;
    auto [it, inserted] = edge_vertex.try_emplace(key, static_cast<int>(mesh.vertices.size()));
    if (inserted) {
      const float va = values[a], vb = values[b];
      // Clamped off the grid points so no two vertices coincide.
      const float t = std::clamp(va / (va - vb), 0.02f, 0.98f);
      mesh.vertices.push_back(pos(a) + t * (pos(b) - pos(a)));
    }
    return it->second;
  };
  // Orients a triangle by combinatorics, not by its (possibly degenerate)
  // geometry: its vertices lie on tetrahedron edges at positive fractions, so
  // det(A - ref, B - ref, C - ref) has the sign of an integer determinant of
  // corner offsets (see the callers); the normal must point from inside to outside.
  auto emit = [&](int v0, int v1, int v2, int det_sign, bool ref_inside) {
    if ((det_sign > 0) == ref_inside) {
      mesh.triangles.emplace_back(v0, v1, v2);
    } else {
      mesh.triangles.emplace_back(v0, v2, v1);
    }
  };
  auto det_sign = [](const Eigen::Vector3i& a, const Eigen::Vector3i& b, const Eigen::Vector3i& c) {
    const int d = a.dot(b.cross(c));
    return d > 0 ? 1 : (d < 0 ? -1 : 0);
  };
  static const int kPerm[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (int z = 0; z + 1 < n.z(); ++z)
    for (int y = 0; y + 1 < n.y(); ++y)
      for (int x = 0; x + 1 < n.x(); ++x) {
        // Skip cubes without a sign change.
        bool any_in = false, any_out = false;
        for (int c = 0; c < 8; ++c) {
          const float v = values[index(x + (c & 1), y + ((c >> 1) & 1), z + ((c >> 2) & 1))];
          (v < 0 ? any_in : any_out) = true;
        }
        if (!(any_in && any_out)) continue;
        for (const auto& perm : kPerm) {
          int64_t g[4];
          Eigen::Vector3i co[4];  // corner offsets within the cube
          co[0] = Eigen::Vector3i::Zero();
          for (int k = 0; k < 3; ++k) {
            co[k + 1] = co[k];
            co[k + 1][perm[k]] += 1;
          }
          for (int k = 0; k < 4; ++k) g[k] = index(x + co[k].x(), y + co[k].y(), z + co[k].z());
          int in[4], out[4], ni = 0, no = 0;
          for (int k = 0; k < 4; ++k) (values[g[k]] < 0 ? in[ni++] : out[no++]) = k;
          if (ni == 0 || no == 0) continue;
          if (ni == 1 || no == 1) {
            const int i = ni == 1 ? in[0] : out[0];
            const int* o = ni == 1 ? out : in;
            emit(vertex_on(g[i], g[o[0]]), vertex_on(g[i], g[o[1]]), vertex_on(g[i], g[o[2]]),
                 det_sign(co[o[0]] - co[i], co[o[1]] - co[i], co[o[2]] - co[i]), ni == 1);
          } else {
            const int a = in[0], b = in[1], c = out[0], d = out[1];
            const int ac = vertex_on(g[a], g[c]), ad = vertex_on(g[a], g[d]);
            const int bd = vertex_on(g[b], g[d]), bc = vertex_on(g[b], g[c]);
            emit(ac, ad, bd, det_sign(co[c] - co[a], co[d] - co[a], co[b] - co[a]), true);
            emit(bd, bc, ac, det_sign(co[d] - co[b], co[c] - co[b], co[a] - co[b]), true);
          }
        }
      }
  return mesh;
}

}  // namespace

Eigen::Matrix3d EulerXyzDegrees(const std::array<double, 3>& angles_deg) {
  const double k = std::numbers::pi / 180.0;
  return (Eigen::AngleAxisd(angles_deg[2] * k, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(angles_deg[1] * k, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(angles_deg[0] * k, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Placement MakePlacement(const std::array<double, 3>& translation_m,
                        const std::array<double, 3>& rotation_deg, double scale) {
  Placement p;
  p.rotation = EulerXyzDegrees(rotation_deg);
  p.translation = Eigen::Vector3d(translation_m[0], translation_m[1], translation_m[2]);
  p.scale = scale;
  return p;
}

void HeadOptions::Check() const {
  MetresPerUnit(mesh_units, "mesh_units");
  for (int k = 0; k < 3; ++k) {
    HAIRLAB_CHECK(std::isfinite(mesh_translation_m[k]) && std::abs(mesh_translation_m[k]) < 100,
                  "mesh_translation_m must be finite metres, got ", mesh_translation_m[k]);
    HAIRLAB_CHECK(std::isfinite(mesh_rotation_deg[k]), "mesh_rotation_deg must be finite");
  }
  CheckPositive("mesh_scale", mesh_scale);
  CheckRange("sdf_voxel_m", sdf_voxel_m, 0.0005, 0.02);
  CheckRange("cranium_width_m", cranium_width_m, 0.05, 0.4);
  CheckRange("cranium_depth_m", cranium_depth_m, 0.05, 0.4);
  CheckRange("cranium_height_m", cranium_height_m, 0.05, 0.4);
  CheckRange("face_width_m", face_width_m, 0.03, 0.4);
  CheckRange("face_depth_m", face_depth_m, 0.03, 0.4);
  CheckRange("face_height_m", face_height_m, 0.03, 0.4);
  CheckRange("neck_radius_m", neck_radius_m, 0.02, 0.2);
  CheckRange("neck_bottom_y_m", neck_bottom_y_m, -1.0, -0.1);
  CheckRange("blend_m", blend_m, 0.0, 0.1);
  CheckRange("mesh_voxel_m", mesh_voxel_m, 0.001, 0.02);
  CheckRange("shoulder_width_m", shoulder_width_m, 0.1, 1.0);
  CheckRange("chest_depth_m", chest_depth_m, 0.05, 0.6);
  CheckRange("shoulder_drop_m", shoulder_drop_m, 0.15, 0.6);
  CheckRange("torso_bottom_y_m", torso_bottom_y_m, -2.0, -0.3);
  CheckRange("clothing_below_m", clothing_below_m, 0.0, 2.0);
  CheckRange("hairline_front_m", hairline_front_m, 0.0, 0.4);
  CheckRange("hairline_side_m", hairline_side_m, 0.0, 0.4);
  CheckRange("hairline_back_m", hairline_back_m, 0.0, 0.4);
}

void Head::Ellipsoid::Set(const Eigen::Vector3f& c, const Eigen::Vector3f& r) {
  centre = c;
  inv_r = r.cwiseInverse();
  inv_r2 = inv_r.cwiseProduct(inv_r);
  max_r = r.maxCoeff();
}

float Head::Ellipsoid::Sdf(const Eigen::Vector3f& q) const {
  // Quilez's ellipsoid bound: exact on the surface, first-order near it.
  const float k0 = q.cwiseProduct(inv_r).norm();
  const float k1 = q.cwiseProduct(inv_r2).norm();
  if (k1 <= 0) return -1.0f / inv_r.maxCoeff();
  return k0 * (k0 - 1.0f) / k1;
}

float Head::ProceduralSdf(const Eigen::Vector3f& p) const {
  const float head = HeadAndNeckSdf(p);
  if (!options_.body) return head;
  // The neck meets the shoulders in a wider blend (the trapezius slope).
  return SmoothMin(head, TorsoSdf(p), 0.04f);
}

// A rounded box: the shoulders are its rounded top edges (radius 7 cm).
float Head::TorsoSdf(const Eigen::Vector3f& p) const {
  const HeadOptions& o = options_;
  constexpr float kRound = 0.07f;
  const float top = top_y_ - static_cast<float>(o.shoulder_drop_m);
  const float bottom = static_cast<float>(o.torso_bottom_y_m);
  const Eigen::Vector3f centre(0, 0.5f * (top + bottom), -0.02f);
  const Eigen::Vector3f half(static_cast<float>(o.shoulder_width_m / 2), 0.5f * (top - bottom),
                             static_cast<float>(o.chest_depth_m / 2));
  const Eigen::Vector3f q = (p - centre).cwiseAbs() - (half - Eigen::Vector3f::Constant(kRound));
  return q.cwiseMax(0.0f).norm() + std::min(q.maxCoeff(), 0.0f) - kRound;
}

float Head::HeadAndNeckSdf(const Eigen::Vector3f& p) const {
  const HeadOptions& o = options_;
  const float blend = static_cast<float>(o.blend_m);
  // A part whose bounding sphere is farther than d + k cannot change
  // SmoothMin(d, part, k) (plus 5 mm of margin for the ellipsoid bound): skip it.
  auto far = [&](const Ellipsoid& e, const Eigen::Vector3f& q, float d, float k) {
    return (q - e.centre).norm() - e.max_r > d + k + 0.005f;
  };
  float d = cranium_.Sdf(p - cranium_.centre);
  // Face and jaw: an ellipsoid below the front of the cranium, narrowing toward the chin.
  if (!far(face_, p, d, blend)) {
    Eigen::Vector3f q = p - face_.centre;
    const float taper = 1.0f - 0.3f * SmoothStep(0.0f, face_half_height_, -q.y());
    q.x() /= taper;
    d = SmoothMin(d, face_.Sdf(q) * taper, blend);
  }
  if (o.nose && !far(nose_, p, d, 0.01f)) d = SmoothMin(d, nose_.Sdf(p - nose_.centre), 0.01f);
  if (o.ears) {  // symmetric: one ear evaluated at |x|
    const Eigen::Vector3f pm(std::abs(p.x()), p.y(), p.z());
    if (!far(ear_, pm, d, 0.006f)) d = SmoothMin(d, ear_.Sdf(pm - ear_.centre), 0.006f);
  }
  const float neck = CylinderSdf(p, 0.0f, -0.02f, static_cast<float>(o.neck_radius_m),
                                 static_cast<float>(o.neck_bottom_y_m), -0.02f);
  return SmoothMin(d, neck, blend);
}

Head Head::Build(const HeadOptions& options, const std::filesystem::path& base_dir) {
  CheckOptions(options);
  Head head;
  head.options_ = options;
  if (options.mesh_file.empty()) {
    head.procedural_ = true;
    const HeadOptions& o = options;
    head.cranium_.Set(
        Eigen::Vector3f(0, 0.03f, -0.01f),
        Eigen::Vector3f(o.cranium_width_m / 2, o.cranium_height_m / 2, o.cranium_depth_m / 2));
    const float fh = static_cast<float>(o.face_height_m / 2);
    head.face_half_height_ = fh;
    head.face_.Set(Eigen::Vector3f(0, -0.11f + fh, 0.09f - o.face_depth_m / 2),
                   Eigen::Vector3f(o.face_width_m / 2, fh, o.face_depth_m / 2));
    head.nose_.Set(Eigen::Vector3f(0, head.face_.centre.y() + 0.3f * fh, 0.088f),
                   Eigen::Vector3f(0.014f, 0.024f, 0.016f));
    head.ear_.Set(Eigen::Vector3f(o.cranium_width_m / 2 - 0.003f, -0.005f, -0.012f),
                  Eigen::Vector3f(0.011f, 0.028f, 0.017f));
    head.cranium_centre_ = Eigen::Vector3f(0, 0.03f, -0.01f);
    head.top_y_ = 0.03f + static_cast<float>(options.cranium_height_m / 2);
    const float h = static_cast<float>(options.mesh_voxel_m);
    const float half_w =
        static_cast<float>(std::max(options.cranium_width_m, options.face_width_m) / 2) + 0.03f;
    Eigen::Vector3f lo(-half_w, static_cast<float>(options.neck_bottom_y_m) - 2 * h, -0.14f);
    Eigen::Vector3f hi(half_w, head.top_y_ + 0.02f, 0.14f);
    if (o.body) {
      lo = lo.cwiseMin(Eigen::Vector3f(-o.shoulder_width_m / 2 - 0.02, o.torso_bottom_y_m - 2 * h,
                                        -0.02 - o.chest_depth_m / 2 - 0.02));
      hi = hi.cwiseMax(Eigen::Vector3f(o.shoulder_width_m / 2 + 0.02, 0, -0.02 + o.chest_depth_m / 2 + 0.02));
    }
    head.mesh_ = MarchingTetrahedra([&](const Eigen::Vector3f& p) { return head.ProceduralSdf(p); },
                                    lo, hi, h);
    // Pull the vertices onto the zero level (marching tetrahedra interpolates linearly).
    ParallelFor(
        0, head.mesh_.NumVertices(),
        [&](int64_t i) {
          Eigen::Vector3f& v = head.mesh_.vertices[i];
          for (int it = 0; it < 2; ++it) v -= head.SignedDistance(v) * head.Gradient(v);
        },
        256);
    if (o.body) {
      // Clothing: the triangles nearer the torso than the head and neck.
      head.SplitBody([&](const Eigen::Vector3f& c) {
        return head.TorsoSdf(c) < head.HeadAndNeckSdf(c);
      });
    }
  } else {
    head.procedural_ = false;
    std::filesystem::path path = options.mesh_file;
    if (path.is_relative()) path = base_dir / path;
    const double unit = MetresPerUnit(options.mesh_units, "mesh_units");
    head.mesh_ = ReadMesh(path, 1.0);
    const Placement place = MakePlacement(options.mesh_translation_m, options.mesh_rotation_deg,
                                          options.mesh_scale * unit);
    for (auto& v : head.mesh_.vertices) v = place * v;
    const Eigen::AlignedBox3f box = head.mesh_.Bounds();
    head.top_y_ = box.max().y();
    // The cranium: the vertices within 10 cm of the top.
    Eigen::AlignedBox3f cranium;
    for (const auto& v : head.mesh_.vertices)
      if (v.y() > head.top_y_ - 0.10f) cranium.extend(v);
    head.cranium_centre_ =
        Eigen::Vector3f(cranium.center().x(), head.top_y_ - 0.09f, cranium.center().z());
    HAIRLAB_CHECK(box.sizes().maxCoeff() < 5.0, path.string(), ": the placed head is ",
                  box.sizes().maxCoeff(), " m across; check mesh_units and mesh_scale");
    head.field_ = MeshDistanceField::Build(head.mesh_, options.sdf_voxel_m, 0.05);
    if (options.body) {
      const float collar = head.top_y_ - static_cast<float>(options.clothing_below_m);
      head.SplitBody([&](const Eigen::Vector3f& c) { return c.y() < collar; });
    }
  }

  // Scalp support: triangles with a vertex above the hairline, and the area
  // above the hairline (partial triangles by a fixed barycentric lattice).
  const std::vector<double> areas = head.mesh_.TriangleAreas();
  double cum = 0;
  for (int64_t t = 0; t < head.mesh_.NumTriangles(); ++t) {
    const auto& tri = head.mesh_.triangles[t];
    int above = 0;
    for (int k = 0; k < 3; ++k) above += head.AboveHairline(head.mesh_.vertices[tri[k]]);
    if (above == 0) continue;
    head.scalp_triangles_.push_back(static_cast<int32_t>(t));
    cum += areas[t];
    head.scalp_cdf_.push_back(cum);
    if (above == 3) {
      head.scalp_area_ += areas[t];
    } else {
      constexpr int kN = 8;
      int inside = 0, count = 0;
      for (int i = 0; i < kN; ++i)
        for (int j = 0; i + j < kN; ++j) {
          const float u = (i + 1.0f / 3) / kN, w = (j + 1.0f / 3) / kN;
          const Eigen::Vector3f& a = head.mesh_.vertices[tri[0]];
          const Eigen::Vector3f p =
              a + u * (head.mesh_.vertices[tri[1]] - a) + w * (head.mesh_.vertices[tri[2]] - a);
          inside += head.AboveHairline(p);
          ++count;
        }
      head.scalp_area_ += areas[t] * inside / count;
    }
  }
  HAIRLAB_CHECK(head.scalp_area_ > 0, "head: no surface above the hairline (check hairline_*_m)");
  return head;
}

void Head::SplitBody(const std::function<bool(const Eigen::Vector3f&)>& clothed) {
  TriangleMesh skin, body;
  std::vector<int32_t> skin_index(mesh_.NumVertices(), -1), body_index(mesh_.NumVertices(), -1);
  auto take = [&](TriangleMesh* m, std::vector<int32_t>* index, int v) {
    if ((*index)[v] < 0) {
      (*index)[v] = static_cast<int32_t>(m->vertices.size());
      m->vertices.push_back(mesh_.vertices[v]);
    }
    return (*index)[v];
  };
  for (const Eigen::Vector3i& t : mesh_.triangles) {
    const Eigen::Vector3f c =
        (mesh_.vertices[t[0]] + mesh_.vertices[t[1]] + mesh_.vertices[t[2]]) / 3.0f;
    const bool is_body = clothed(c);
    TriangleMesh* m = is_body ? &body : &skin;
    std::vector<int32_t>* index = is_body ? &body_index : &skin_index;
    m->triangles.emplace_back(take(m, index, t[0]), take(m, index, t[1]), take(m, index, t[2]));
  }
  mesh_ = std::move(skin);
  body_mesh_ = std::move(body);
}

float Head::SignedDistance(const Eigen::Vector3f& p) const {
  return procedural_ ? ProceduralSdf(p) : field_.SignedDistance(p);
}

Eigen::Vector3f Head::Gradient(const Eigen::Vector3f& p) const {
  if (!procedural_) return field_.Gradient(p);
  // Tetrahedral differences (4 evaluations instead of 6).
  constexpr float h = 0.0005f;
  const Eigen::Vector3f k0(1, -1, -1), k1(-1, -1, 1), k2(-1, 1, -1), k3(1, 1, 1);
  const Eigen::Vector3f g = k0 * ProceduralSdf(p + h * k0) + k1 * ProceduralSdf(p + h * k1) +
                            k2 * ProceduralSdf(p + h * k2) + k3 * ProceduralSdf(p + h * k3);
  const float len = g.norm();
  return len > 0 ? Eigen::Vector3f(g / len) : Eigen::Vector3f::UnitY();
}

Eigen::Vector3f Head::PushOut(const Eigen::Vector3f& p, float clearance) const {
  Eigen::Vector3f q = p;
  float d = SignedDistance(q);
  for (int outer = 0; outer < 3 && d < clearance; ++outer) {
    // Newton steps along one gradient (it turns slowly), overshooting a little
    // so the loop ends on the safe side of a curved surface.
    const Eigen::Vector3f g = Gradient(q);
    for (int it = 0; it < 3 && d < clearance; ++it) {
      q += (clearance - d + 1e-5f) * g;
      d = SignedDistance(q);
    }
  }
  return q;
}

float Head::Azimuth(const Eigen::Vector3f& p) const {
  return std::atan2(p.x() - cranium_centre_.x(), p.z() - cranium_centre_.z());
}

float Head::HairlineY(float azimuth) const {
  const float t = std::abs(azimuth) / (kPi / 2);  // 0 front, 1 side, 2 back
  const float front = static_cast<float>(options_.hairline_front_m);
  const float side = static_cast<float>(options_.hairline_side_m);
  const float back = static_cast<float>(options_.hairline_back_m);
  float below;
  if (t <= 1) {
    below = front + (side - front) * 0.5f * (1 - std::cos(kPi * t));
  } else {
    below = side + (back - side) * 0.5f * (1 - std::cos(kPi * std::min(t - 1, 1.0f)));
  }
  return top_y_ - below;
}

bool Head::AboveHairline(const Eigen::Vector3f& p) const { return p.y() >= HairlineY(Azimuth(p)); }

ScalpPoint Head::SampleScalp(Rng& rng) const {
  const double total = scalp_cdf_.back();
  for (int attempt = 0; attempt < 10000; ++attempt) {
    const double r = rng.Uniform() * total;
    const size_t k =
        std::min(static_cast<size_t>(std::upper_bound(scalp_cdf_.begin(), scalp_cdf_.end(), r) -
                                     scalp_cdf_.begin()),
                 scalp_cdf_.size() - 1);
    const auto& tri = mesh_.triangles[scalp_triangles_[k]];
    double u = rng.Uniform(), v = rng.Uniform();
    if (u + v > 1) {
      u = 1 - u;
      v = 1 - v;
    }
    const Eigen::Vector3f& a = mesh_.vertices[tri[0]];
    Eigen::Vector3f p = a + static_cast<float>(u) * (mesh_.vertices[tri[1]] - a) +
                        static_cast<float>(v) * (mesh_.vertices[tri[2]] - a);
    if (!AboveHairline(p)) continue;
    for (int it = 0; it < 3; ++it) p -= SignedDistance(p) * Gradient(p);
    if (!AboveHairline(p)) continue;  // the projection crossed the hairline
    return {p, Gradient(p)};
  }
  Fail("head: could not sample the scalp (hairline excludes almost everything)");
}

std::string Head::BriefReport() const {
  return StrCat("head: ", procedural_ ? "procedural" : options_.mesh_file, ", ",
                mesh_.NumVertices(), " vertices, ", mesh_.NumTriangles(), " triangles, scalp ",
                scalp_area_ * 1e4, " cm^2");
}

}  // namespace hairlab
