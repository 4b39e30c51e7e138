#include "sim/mesh.h"

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <string_view>
#include <unordered_map>

#include "core/error.h"
#include "core/fs.h"
#include "core/parallel.h"
#include "core/ply.h"

namespace hairlab {

Eigen::AlignedBox3f TriangleMesh::Bounds() const {
  Eigen::AlignedBox3f box;
  for (const auto& v : vertices) box.extend(v);
  return box;
}

void TriangleMesh::Transform(const Rigid3& t) {
  for (auto& v : vertices) v = t * v;
}

void TriangleMesh::Scale(double s) {
  for (auto& v : vertices) v = (v.cast<double>() * s).cast<float>();
}

void TriangleMesh::Append(const TriangleMesh& other) {
  const int base = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  triangles.reserve(triangles.size() + other.triangles.size());
  for (const auto& t : other.triangles) triangles.push_back(t + Eigen::Vector3i::Constant(base));
}

std::vector<double> TriangleMesh::TriangleAreas() const {
  std::vector<double> areas(triangles.size());
  for (size_t i = 0; i < triangles.size(); ++i) {
    const Eigen::Vector3d a = vertices[triangles[i][0]].cast<double>();
    const Eigen::Vector3d b = vertices[triangles[i][1]].cast<double>();
    const Eigen::Vector3d c = vertices[triangles[i][2]].cast<double>();
    areas[i] = 0.5 * (b - a).cross(c - a).norm();
  }
  return areas;
}

double TriangleMesh::SurfaceArea() const {
  double sum = 0;
  for (double a : TriangleAreas()) sum += a;
  return sum;
}

std::vector<Eigen::Vector3f> TriangleMesh::VertexNormals() const {
  std::vector<Eigen::Vector3f> normals(vertices.size(), Eigen::Vector3f::Zero());
  for (const auto& t : triangles) {
    const Eigen::Vector3f n =
        (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]);
    for (int k = 0; k < 3; ++k) normals[t[k]] += n;  // area-weighted (|n| = 2 area)
  }
  for (auto& n : normals) {
    const float len = n.norm();
    n = len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f::Zero();
  }
  return normals;
}

void TriangleMesh::Validate(const std::string& where) const {
  for (size_t i = 0; i < vertices.size(); ++i)
    HAIRLAB_CHECK(vertices[i].allFinite(), where, ": vertex ", i, " is not finite");
  const int n = static_cast<int>(vertices.size());
  for (size_t i = 0; i < triangles.size(); ++i)
    for (int k = 0; k < 3; ++k)
      HAIRLAB_CHECK(triangles[i][k] >= 0 && triangles[i][k] < n, where, ": triangle ", i,
                    " has vertex index ", triangles[i][k], " out of range [0, ", n, ")");
}

// ---------------------------------------------------------------- OBJ

namespace {

std::string Lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool ParseFloat(std::string_view token, float* out) {
  // std::from_chars for float is available in GCC 12.
  const char* begin = token.data();
  const char* end = token.data() + token.size();
  if (begin != end && *begin == '+') ++begin;
  auto [ptr, ec] = std::from_chars(begin, end, *out);
  return ec == std::errc() && ptr == end;
}

bool ParseInt(std::string_view token, int64_t* out) {
  const char* begin = token.data();
  const char* end = token.data() + token.size();
  if (begin != end && *begin == '+') ++begin;
  auto [ptr, ec] = std::from_chars(begin, end, *out);
  return ec == std::errc() && ptr == end;
}

// Splits on blanks (spaces, tabs, CR).
void Tokens(std::string_view line, std::vector<std::string_view>* out) {
  out->clear();
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    size_t j = i;
    while (j < line.size() && !(line[j] == ' ' || line[j] == '\t' || line[j] == '\r')) ++j;
    if (j > i) out->push_back(line.substr(i, j - i));
    i = j;
  }
}

// Triangulates one polygon face (vertex indices in order, counter-clockwise
// seen from outside) and appends its triangles. A triangle stays; a quad is
// split along its shorter diagonal (the better pair for a bent quad); larger
// polygons are ear-clipped in the plane of their Newell normal, so concave
// ones (the n-gons of sculpted busts) triangulate inside their outline. A
// polygon the ear clipping cannot finish (self-intersecting, degenerate) is
// fanned from its first vertex.
void TriangulatePolygon(const std::vector<Eigen::Vector3f>& v, const std::vector<int>& face,
                        std::vector<Eigen::Vector3i>* out) {
  const size_t n = face.size();
  if (n == 3) {
    out->emplace_back(face[0], face[1], face[2]);
    return;
  }
  if (n == 4) {
    const float d02 = (v[face[0]] - v[face[2]]).squaredNorm();
    const float d13 = (v[face[1]] - v[face[3]]).squaredNorm();
    if (d02 <= d13) {
      out->emplace_back(face[0], face[1], face[2]);
      out->emplace_back(face[0], face[2], face[3]);
    } else {
      out->emplace_back(face[0], face[1], face[3]);
      out->emplace_back(face[1], face[2], face[3]);
    }
    return;
  }
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();  // Newell's method
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& a = v[face[i]];
    const Eigen::Vector3f& b = v[face[(i + 1) % n]];
    normal += Eigen::Vector3f((a.y() - b.y()) * (a.z() + b.z()), (a.z() - b.z()) * (a.x() + b.x()),
                              (a.x() - b.x()) * (a.y() + b.y()));
  }
  std::vector<int> ring(face);
  const size_t before = out->size();
  if (normal.norm() > 0) {
    normal.normalize();
    const Eigen::Vector3f u =
        (std::abs(normal.x()) < 0.9f ? Eigen::Vector3f::UnitX() : Eigen::Vector3f::UnitY())
            .cross(normal)
            .normalized();
    const Eigen::Vector3f w = normal.cross(u);
    auto p2 = [&](int i) { return Eigen::Vector2f(v[i].dot(u), v[i].dot(w)); };
    auto cross = [](const Eigen::Vector2f& a, const Eigen::Vector2f& b, const Eigen::Vector2f& c) {
      return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
    };
    // (u, w, normal) is right-handed, so a counter-clockwise polygon turns left.
    size_t guard = 0;
    while (ring.size() > 3 && guard++ < 4 * n * n) {
      bool clipped = false;
      const size_t m = ring.size();
      for (size_t i = 0; i < m; ++i) {
        const int ia = ring[(i + m - 1) % m], ib = ring[i], ic = ring[(i + 1) % m];
        const Eigen::Vector2f a = p2(ia), b = p2(ib), c = p2(ic);
        if (cross(a, b, c) <= 0) continue;  // reflex or flat corner: not an ear
        bool empty = true;
        for (size_t j = 0; j < m && empty; ++j) {
          const int ij = ring[j];
          if (ij == ia || ij == ib || ij == ic) continue;
          const Eigen::Vector2f q = p2(ij);
          empty = !(cross(a, b, q) >= 0 && cross(b, c, q) >= 0 && cross(c, a, q) >= 0);
        }
        if (!empty) continue;
        out->emplace_back(ia, ib, ic);
        ring.erase(ring.begin() + static_cast<std::ptrdiff_t>(i));
        clipped = true;
        break;
      }
      if (!clipped) break;
    }
    if (ring.size() == 3) {
      out->emplace_back(ring[0], ring[1], ring[2]);
      return;
    }
  }
  out->resize(before);  // not clipped to the end: fan the whole polygon
  for (size_t k = 1; k + 1 < n; ++k) out->emplace_back(face[0], face[k], face[k + 1]);
}

TriangleMesh ReadObj(const std::filesystem::path& path, double metres_per_unit) {
  const std::string bytes = ReadFileBytes(path);
  const std::string where = path.string();
  TriangleMesh mesh;
  std::vector<std::string_view> tok;
  std::vector<int> face;
  size_t pos = 0;
  int64_t line_no = 0;
  while (pos < bytes.size()) {
    size_t end = bytes.find('\n', pos);
    if (end == std::string::npos) end = bytes.size();
    std::string_view line(bytes.data() + pos, end - pos);
    pos = end + 1;
    ++line_no;
    const size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    Tokens(line, &tok);
    if (tok.empty()) continue;
    if (tok[0] == "v") {
      HAIRLAB_CHECK(tok.size() >= 4, where, ":", line_no, ": a vertex needs 3 coordinates");
      Eigen::Vector3f v;
      for (int k = 0; k < 3; ++k) {
        HAIRLAB_CHECK(ParseFloat(tok[1 + k], &v[k]), where, ":", line_no,
                      ": bad vertex coordinate '", tok[1 + k], "'");
      }
      HAIRLAB_CHECK(v.allFinite(), where, ":", line_no, ": vertex coordinate is not finite");
      mesh.vertices.push_back((v.cast<double>() * metres_per_unit).cast<float>());
    } else if (tok[0] == "f") {
      HAIRLAB_CHECK(tok.size() >= 4, where, ":", line_no, ": a face needs at least 3 vertices");
      face.clear();
      const int64_t n = static_cast<int64_t>(mesh.vertices.size());
      for (size_t k = 1; k < tok.size(); ++k) {
        std::string_view t = tok[k];
        const size_t slash = t.find('/');
        if (slash != std::string_view::npos) t = t.substr(0, slash);
        int64_t idx = 0;
        HAIRLAB_CHECK(ParseInt(t, &idx), where, ":", line_no, ": bad face index '", tok[k], "'");
        // 1-based; negative indices count back from the last vertex read so far.
        const int64_t zero_based = idx > 0 ? idx - 1 : n + idx;
        HAIRLAB_CHECK(idx != 0 && zero_based >= 0 && zero_based < n, where, ":", line_no,
                      ": face index ", idx, " out of range (", n, " vertices so far)");
        face.push_back(static_cast<int>(zero_based));
      }
      TriangulatePolygon(mesh.vertices, face, &mesh.triangles);
    }
    // vt, vn, o, g, s, usemtl, mtllib, l, ...: not needed for a head.
  }
  HAIRLAB_CHECK(!mesh.triangles.empty(), where, ": no faces (expected 'f' records)");
  return mesh;
}

// ---------------------------------------------------------------- PLY

TriangleMesh ReadPly(const std::filesystem::path& path, double metres_per_unit) {
  const std::string bytes = ReadFileBytes(path);
  const std::string where = path.string();
  const PlyHeader header = ParsePlyHeader(bytes, where);
  const std::vector<PlyElement>& elements = header.elements;
  TriangleMesh mesh;
  PlyValueReader body(bytes, header, where);
  bool have_vertices = false, have_faces = false;
  for (const auto& e : elements) {
    if (e.name == "vertex") {
      int ix = -1, iy = -1, iz = -1;
      for (size_t k = 0; k < e.props.size(); ++k) {
        if (e.props[k].name == "x") ix = static_cast<int>(k);
        if (e.props[k].name == "y") iy = static_cast<int>(k);
        if (e.props[k].name == "z") iz = static_cast<int>(k);
      }
      HAIRLAB_CHECK(ix >= 0 && iy >= 0 && iz >= 0, where, ": vertex element lacks x, y or z");
      mesh.vertices.resize(e.count);
      for (int64_t i = 0; i < e.count; ++i) {
        Eigen::Vector3d v = Eigen::Vector3d::Zero();
        for (size_t k = 0; k < e.props.size(); ++k) {
          const auto& p = e.props[k];
          if (p.is_list) {
            const int64_t n = static_cast<int64_t>(body.Next(p.count_type, "a list count"));
            for (int64_t j = 0; j < n; ++j) body.Next(p.type, p.name);
            continue;
          }
          const double value = body.Next(p.type, p.name);
          if (static_cast<int>(k) == ix) v.x() = value;
          if (static_cast<int>(k) == iy) v.y() = value;
          if (static_cast<int>(k) == iz) v.z() = value;
        }
        HAIRLAB_CHECK(v.allFinite(), where, ": vertex ", i, " is not finite");
        mesh.vertices[i] = (v * metres_per_unit).cast<float>();
      }
      have_vertices = true;
    } else if (e.name == "face") {
      int il = -1;
      for (size_t k = 0; k < e.props.size(); ++k)
        if (e.props[k].is_list &&
            (e.props[k].name == "vertex_indices" || e.props[k].name == "vertex_index"))
          il = static_cast<int>(k);
      HAIRLAB_CHECK(il >= 0, where, ": face element lacks a vertex_indices list");
      HAIRLAB_CHECK(have_vertices, where, ": faces come before the vertices");
      const int64_t nv = static_cast<int64_t>(mesh.vertices.size());
      std::vector<int> face;
      for (int64_t i = 0; i < e.count; ++i) {
        for (size_t k = 0; k < e.props.size(); ++k) {
          const auto& p = e.props[k];
          if (!p.is_list) {
            body.Next(p.type, p.name);
            continue;
          }
          const double nd = body.Next(p.count_type, "a list count");
          HAIRLAB_CHECK(nd >= 0 && nd < 1e6, where, ": face ", i, " has a bad vertex count ", nd);
          const int64_t n = static_cast<int64_t>(nd);
          if (static_cast<int>(k) != il) {
            for (int64_t j = 0; j < n; ++j) body.Next(p.type, p.name);
            continue;
          }
          HAIRLAB_CHECK(n >= 3, where, ": face ", i, " has ", n, " vertices (expected >= 3)");
          face.clear();
          for (int64_t j = 0; j < n; ++j) {
            const double idx = body.Next(p.type, p.name);
            HAIRLAB_CHECK(idx >= 0 && idx < nv && idx == std::floor(idx), where, ": face ", i,
                          " has vertex index ", idx, " out of range [0, ", nv, ")");
            face.push_back(static_cast<int>(idx));
          }
          for (size_t j = 1; j + 1 < face.size(); ++j)
            mesh.triangles.emplace_back(face[0], face[j], face[j + 1]);
        }
      }
      have_faces = true;
    } else {
      // Other elements (edges, materials): skip their values.
      for (int64_t i = 0; i < e.count; ++i)
        for (const auto& p : e.props) {
          if (p.is_list) {
            const int64_t n = static_cast<int64_t>(body.Next(p.count_type, "a list count"));
            for (int64_t j = 0; j < n; ++j) body.Next(p.type, p.name);
          } else {
            body.Next(p.type, p.name);
          }
        }
    }
  }
  HAIRLAB_CHECK(have_vertices && have_faces && !mesh.triangles.empty(), where,
                ": expected 'element vertex' and a non-empty 'element face'");
  return mesh;
}

}  // namespace

TriangleMesh ReadMesh(const std::filesystem::path& path, double metres_per_unit) {
  HAIRLAB_CHECK(std::isfinite(metres_per_unit) && metres_per_unit > 0, path.string(),
                ": metres per unit must be positive, got ", metres_per_unit);
  const std::string ext = Lower(path.extension().string());
  TriangleMesh mesh;
  if (ext == ".obj") {
    mesh = ReadObj(path, metres_per_unit);
  } else if (ext == ".ply") {
    mesh = ReadPly(path, metres_per_unit);
  } else {
    Fail(path.string(), ": unknown mesh format '", ext, "' (expected .obj or .ply)");
  }
  mesh.Validate(path.string());
  return mesh;
}

void WriteObj(const std::filesystem::path& path, const TriangleMesh& mesh) {
  std::ostringstream out;
  out.precision(9);
  for (const auto& v : mesh.vertices) out << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  for (const auto& t : mesh.triangles)
    out << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
  AtomicWriteFile(path, out.str());
}

// ---------------------------------------------------------------- distance

namespace {

// Closest point on a triangle (Ericson, Real-Time Collision Detection 5.1.5),
// with the feature it lies on: 0 face, 1-3 vertex a/b/c, 4 edge ab, 5 edge bc, 6 edge ca.
Eigen::Vector3f ClosestPointFeature(const Eigen::Vector3f& p, const Eigen::Vector3f& a,
                                    const Eigen::Vector3f& b, const Eigen::Vector3f& c,
                                    int* feature) {
  const Eigen::Vector3f ab = b - a, ac = c - a, ap = p - a;
  const float d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) {
    *feature = 1;
    return a;
  }
  const Eigen::Vector3f bp = p - b;
  const float d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) {
    *feature = 2;
    return b;
  }
  const float vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    *feature = 4;
    return a + (d1 / (d1 - d3)) * ab;
  }
  const Eigen::Vector3f cp = p - c;
  const float d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) {
    *feature = 3;
    return c;
  }
  const float vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    *feature = 6;
    return a + (d2 / (d2 - d6)) * ac;
  }
  const float va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    *feature = 5;
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  }
  const float denom = va + vb + vc;
  if (!(std::abs(denom) > 0)) {  // degenerate triangle
    *feature = 1;
    return a;
  }
  *feature = 0;
  return a + ab * (vb / denom) + ac * (vc / denom);
}

}  // namespace

Eigen::Vector3f ClosestPointOnTriangle(const Eigen::Vector3f& p, const Eigen::Vector3f& a,
                                       const Eigen::Vector3f& b, const Eigen::Vector3f& c) {
  int feature = 0;
  return ClosestPointFeature(p, a, b, c, &feature);
}

MeshDistanceField MeshDistanceField::Build(const TriangleMesh& mesh, double voxel_m,
                                           double padding_m) {
  HAIRLAB_CHECK(voxel_m > 0 && padding_m >= 0, "MeshDistanceField: voxel must be positive");
  HAIRLAB_CHECK(!mesh.triangles.empty(), "MeshDistanceField: the mesh has no triangles");
  MeshDistanceField f;
  const Eigen::AlignedBox3f bounds = mesh.Bounds();
  f.voxel_ = static_cast<float>(voxel_m);
  f.origin_ = bounds.min() - Eigen::Vector3f::Constant(static_cast<float>(padding_m));
  const Eigen::Vector3f extent = bounds.sizes() + Eigen::Vector3f::Constant(2 * padding_m);
  for (int k = 0; k < 3; ++k)
    f.size_[k] = std::max(2, static_cast<int>(std::ceil(extent[k] / f.voxel_)) + 1);
  const int64_t total = static_cast<int64_t>(f.size_.x()) * f.size_.y() * f.size_.z();
  HAIRLAB_CHECK(total < 400'000'000, "MeshDistanceField: grid of ", f.size_.transpose(),
                " voxels is too large (raise the voxel size)");
  f.box_ = Eigen::AlignedBox3f(
      f.origin_, f.origin_ + (f.size_ - Eigen::Vector3i::Ones()).cast<float>() * f.voxel_);

  // Pseudonormals (Baerentzen & Aanaes): face normals, angle-weighted vertex
  // normals, and edge normals = sum of the adjacent faces' normals.
  const int64_t nt = mesh.NumTriangles();
  std::vector<Eigen::Vector3f> face_n(nt);
  std::vector<Eigen::Vector3f> vert_n(mesh.vertices.size(), Eigen::Vector3f::Zero());
  std::unordered_map<uint64_t, Eigen::Vector3f> edge_n;
  auto edge_key = [](int a, int b) {
    if (a > b) std::swap(a, b);
    return (static_cast<uint64_t>(a) << 32) | static_cast<uint32_t>(b);
  };
  for (int64_t t = 0; t < nt; ++t) {
    const auto& tri = mesh.triangles[t];
    const Eigen::Vector3f& a = mesh.vertices[tri[0]];
    const Eigen::Vector3f& b = mesh.vertices[tri[1]];
    const Eigen::Vector3f& c = mesh.vertices[tri[2]];
    Eigen::Vector3f n = (b - a).cross(c - a);
    const float len = n.norm();
    n = len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f::Zero();
    face_n[t] = n;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3f& p0 = mesh.vertices[tri[k]];
      const Eigen::Vector3f e1 = mesh.vertices[tri[(k + 1) % 3]] - p0;
      const Eigen::Vector3f e2 = mesh.vertices[tri[(k + 2) % 3]] - p0;
      const float l1 = e1.norm(), l2 = e2.norm();
      if (l1 > 0 && l2 > 0) {
        const float angle = std::acos(std::clamp(e1.dot(e2) / (l1 * l2), -1.0f, 1.0f));
        vert_n[tri[k]] += angle * n;
      }
      auto [it, inserted] = edge_n.try_emplace(edge_key(tri[k], tri[(k + 1) % 3]), n);
      if (!inserted) it->second += n;
    }
  }

  // Closest triangle per voxel: exact near the surface (every triangle's
  // bounding box grown by 2 voxels), then two raster sweeps that pass each
  // voxel's closest-triangle candidate to its neighbours (a closest-point
  // transform; a few percent error far from the surface, where it does not matter).
  std::vector<float> dist(total, std::numeric_limits<float>::infinity());
  std::vector<int32_t> closest(total, -1);
  auto index = [&](int x, int y, int z) {
    return (static_cast<int64_t>(z) * f.size_.y() + y) * f.size_.x() + x;
  };
  auto voxel_pos = [&](int x, int y, int z) {
    return Eigen::Vector3f(f.origin_ + Eigen::Vector3f(x, y, z) * f.voxel_);
  };
  auto tri_dist = [&](const Eigen::Vector3f& p, int32_t t) {
    const auto& tri = mesh.triangles[t];
    return (ClosestPointOnTriangle(p, mesh.vertices[tri[0]], mesh.vertices[tri[1]],
                                   mesh.vertices[tri[2]]) -
            p)
        .squaredNorm();
  };
  for (int64_t t = 0; t < nt; ++t) {
    const auto& tri = mesh.triangles[t];
    Eigen::AlignedBox3f tb;
    for (int k = 0; k < 3; ++k) tb.extend(mesh.vertices[tri[k]]);
    Eigen::Vector3i lo, hi;
    for (int k = 0; k < 3; ++k) {
      lo[k] =
          std::max(0, static_cast<int>(std::floor((tb.min()[k] - f.origin_[k]) / f.voxel_)) - 2);
      hi[k] = std::min(f.size_[k] - 1,
                       static_cast<int>(std::ceil((tb.max()[k] - f.origin_[k]) / f.voxel_)) + 2);
    }
    for (int z = lo.z(); z <= hi.z(); ++z)
      for (int y = lo.y(); y <= hi.y(); ++y)
        for (int x = lo.x(); x <= hi.x(); ++x) {
          const int64_t i = index(x, y, z);
          const float d = tri_dist(voxel_pos(x, y, z), static_cast<int32_t>(t));
          if (d < dist[i]) {
            dist[i] = d;
            closest[i] = static_cast<int32_t>(t);
          }
        }
  }
  for (int pass = 0; pass < 2; ++pass) {
    const int dir = pass == 0 ? 1 : -1;
    const int z0 = dir > 0 ? 0 : f.size_.z() - 1, z1 = dir > 0 ? f.size_.z() : -1;
    const int y0 = dir > 0 ? 0 : f.size_.y() - 1, y1 = dir > 0 ? f.size_.y() : -1;
    const int x0 = dir > 0 ? 0 : f.size_.x() - 1, x1 = dir > 0 ? f.size_.x() : -1;
    for (int z = z0; z != z1; z += dir)
      for (int y = y0; y != y1; y += dir)
        for (int x = x0; x != x1; x += dir) {
          const int64_t i = index(x, y, z);
          const Eigen::Vector3f p = voxel_pos(x, y, z);
          // The 13 neighbours already visited in this raster order.
          for (int dz = -1; dz <= 0; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) {
                if (dz == 0 && (dy > 0 || (dy == 0 && dx >= 0))) continue;
                const int nx = x + dir * dx, ny = y + dir * dy, nz = z + dir * dz;
                if (nx < 0 || ny < 0 || nz < 0 || nx >= f.size_.x() || ny >= f.size_.y() ||
                    nz >= f.size_.z())
                  continue;
                const int32_t t = closest[index(nx, ny, nz)];
                if (t < 0 || t == closest[i]) continue;
                const float d = tri_dist(p, t);
                if (d < dist[i]) {
                  dist[i] = d;
                  closest[i] = t;
                }
              }
        }
  }

  // Signs from the pseudonormal of the closest feature.
  f.values_.resize(total);
  ParallelFor(0, f.size_.z(), [&](int64_t zz) {
    const int z = static_cast<int>(zz);
    for (int y = 0; y < f.size_.y(); ++y)
      for (int x = 0; x < f.size_.x(); ++x) {
        const int64_t i = index(x, y, z);
        const int32_t t = closest[i];
        const Eigen::Vector3f p = voxel_pos(x, y, z);
        if (t < 0) {  // unreachable with a non-empty mesh; kept safe
          f.values_[i] = std::numeric_limits<float>::max();
          continue;
        }
        const auto& tri = mesh.triangles[t];
        int feature = 0;
        const Eigen::Vector3f q = ClosestPointFeature(
            p, mesh.vertices[tri[0]], mesh.vertices[tri[1]], mesh.vertices[tri[2]], &feature);
        Eigen::Vector3f n;
        switch (feature) {
          case 0:
            n = face_n[t];
            break;
          case 1:
          case 2:
          case 3:
            n = vert_n[tri[feature - 1]];
            break;
          case 4:
            n = edge_n.at(edge_key(tri[0], tri[1]));
            break;
          case 5:
            n = edge_n.at(edge_key(tri[1], tri[2]));
            break;
          default:
            n = edge_n.at(edge_key(tri[2], tri[0]));
            break;
        }
        const float d = std::sqrt(dist[i]);
        f.values_[i] = (p - q).dot(n) < 0 ? -d : d;
      }
  });
  return f;
}

float MeshDistanceField::SignedDistance(const Eigen::Vector3f& p) const {
  const Eigen::Vector3f clamped = p.cwiseMax(box_.min()).cwiseMin(box_.max());
  const float outside = (p - clamped).norm();
  const Eigen::Vector3f g = (clamped - origin_) / voxel_;
  int i[3];
  float w[3];
  for (int k = 0; k < 3; ++k) {
    i[k] = std::clamp(static_cast<int>(std::floor(g[k])), 0, size_[k] - 2);
    w[k] = std::clamp(g[k] - i[k], 0.0f, 1.0f);
  }
  float v = 0;
  for (int c = 0; c < 8; ++c) {
    const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
    const float weight = (dx ? w[0] : 1 - w[0]) * (dy ? w[1] : 1 - w[1]) * (dz ? w[2] : 1 - w[2]);
    v += weight * At(i[0] + dx, i[1] + dy, i[2] + dz);
  }
  return v + outside;
}

Eigen::Vector3f MeshDistanceField::Gradient(const Eigen::Vector3f& p) const {
  // Central differences over half a voxel: the trilinear field is smooth enough
  // for pushing strands out, and this is continuous across voxel faces.
  const float h = 0.5f * voxel_;
  Eigen::Vector3f g;
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3f a = p, b = p;
    a[k] += h;
    b[k] -= h;
    g[k] = SignedDistance(a) - SignedDistance(b);
  }
  const float len = g.norm();
  return len > 0 ? Eigen::Vector3f(g / len) : Eigen::Vector3f::UnitY();
}

}  // namespace hairlab
