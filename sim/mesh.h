// Triangle meshes for heads (and anything else the simulator renders), their
// readers, and a voxel signed distance field built from a mesh.
//
// ReadMesh takes Wavefront .obj (v / f records; polygons are fan-triangulated;
// negative, i.e. relative, indices; v/vt/vn index forms) and .ply (ASCII or
// binary little/big endian; `element vertex` with x y z, `element face` with a
// `vertex_indices` (or `vertex_index`) list), scaled to metres by
// `metres_per_unit`. Bad files (truncated, an index out of range, a non-finite
// coordinate, an unknown format) throw hairlab::Error naming the file.
//
// MeshDistanceField is what the simulator's collision queries use for a head
// that comes from a mesh file (docs/simulator.md, "Heads"): exact closest-triangle
// distances on a regular voxel grid (a few mm), signed by the angle-weighted
// pseudonormal of the closest feature (Baerentzen & Aanaes 2005), so meshes
// with small holes (eyes, an open neck) still get a sensible inside.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "core/transform.h"

namespace hairlab {

struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;   // metres
  std::vector<Eigen::Vector3i> triangles;  // counter-clockwise seen from outside

  int64_t NumVertices() const { return static_cast<int64_t>(vertices.size()); }
  int64_t NumTriangles() const { return static_cast<int64_t>(triangles.size()); }
  Eigen::AlignedBox3f Bounds() const;
  void Transform(const Rigid3& t);
  // Multiplies every coordinate by `s`.
  void Scale(double s);
  void Append(const TriangleMesh& other);
  // Area of each triangle (m^2) and their sum.
  std::vector<double> TriangleAreas() const;
  double SurfaceArea() const;
  // Unit area-weighted vertex normals (zero for an isolated vertex).
  std::vector<Eigen::Vector3f> VertexNormals() const;
  // Throws Error naming `where` when an index is out of range or a vertex is not finite.
  void Validate(const std::string& where) const;
};

TriangleMesh ReadMesh(const std::filesystem::path& path, double metres_per_unit);
// Writes a .obj (v / f), atomically; for inspection in a mesh viewer.
void WriteObj(const std::filesystem::path& path, const TriangleMesh& mesh);

// Closest point on triangle (a, b, c) to p.
Eigen::Vector3f ClosestPointOnTriangle(const Eigen::Vector3f& p, const Eigen::Vector3f& a,
                                       const Eigen::Vector3f& b, const Eigen::Vector3f& c);

// Signed distance to a mesh sampled on a voxel grid, trilinearly interpolated.
// Outside the grid the distance grows with the distance to the grid box.
class MeshDistanceField {
 public:
  MeshDistanceField() = default;
  // `voxel_m` grid spacing; the grid covers the mesh bounds plus `padding_m`.
  static MeshDistanceField Build(const TriangleMesh& mesh, double voxel_m, double padding_m);

  bool empty() const { return values_.empty(); }
  float SignedDistance(const Eigen::Vector3f& p) const;      // metres, negative inside
  Eigen::Vector3f Gradient(const Eigen::Vector3f& p) const;  // unit; trilinear derivative
  const Eigen::AlignedBox3f& box() const { return box_; }
  double voxel_m() const { return voxel_; }
  Eigen::Vector3i size() const { return size_; }

 private:
  float At(int x, int y, int z) const {
    return values_[(static_cast<int64_t>(z) * size_.y() + y) * size_.x() + x];
  }
  Eigen::AlignedBox3f box_;
  Eigen::Vector3f origin_ = Eigen::Vector3f::Zero();
  Eigen::Vector3i size_ = Eigen::Vector3i::Zero();
  float voxel_ = 0;
  std::vector<float> values_;
};

}  // namespace hairlab
