#include "sim/mesh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>

#include "core/error.h"
#include "core/fs.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

// Expects ReadMesh to throw an Error whose message names the file.
void ExpectErrorNamingFile(const std::filesystem::path& path) {
  try {
    ReadMesh(path, 1.0);
    ADD_FAILURE() << "expected an error for " << path;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path.filename().string()), std::string::npos) << e.what();
  }
}

TEST(Mesh, ReadObjFansPolygonsAndNegativeIndices) {
  testing::ScratchDir dir;
  WriteText(dir / "quad.obj",
            "# a unit square and a triangle with relative indices\n"
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
            "vt 0 0\nvn 0 0 1\n"
            "f 1/1/1 2/1/1 3/1/1 4/1/1\n"
            "v 0 0 1\n"
            "f -1 -5 -4\n"
            "f 1//1 3//1 5//1\r\n");
  const TriangleMesh m = ReadMesh(dir / "quad.obj", 0.01);  // centimetres
  ASSERT_EQ(m.NumVertices(), 5);
  ASSERT_EQ(m.NumTriangles(), 4);
  EXPECT_EQ(m.triangles[0], Eigen::Vector3i(0, 1, 2));
  EXPECT_EQ(m.triangles[1], Eigen::Vector3i(0, 2, 3));
  EXPECT_EQ(m.triangles[2], Eigen::Vector3i(4, 0, 1));
  EXPECT_EQ(m.triangles[3], Eigen::Vector3i(0, 2, 4));
  EXPECT_TRUE(m.vertices[2].isApprox(Eigen::Vector3f(0.01f, 0.01f, 0)));
  // Unit square (1 cm^2) + the triangle (0,0,1),(0,0,0),(1,0,0) (0.5 cm^2) + the
  // triangle (0,0,0),(1,1,0),(0,0,1) (sqrt(2)/2 cm^2).
  EXPECT_NEAR(m.SurfaceArea(), (1 + 0.5 + std::sqrt(2.0) / 2) * 1e-4, 1e-9);
  const Eigen::AlignedBox3f box = m.Bounds();
  EXPECT_FLOAT_EQ(box.max().z(), 0.01f);
}

TEST(Mesh, ReadObjSplitsQuadsAlongTheShorterDiagonalAndClipsConcavePolygons) {
  testing::ScratchDir dir;
  // A quad folded along its 1-3 diagonal (shorter than 0-2): two triangles on that diagonal.
  // An L-shaped hexagon (concave at vertex 9): fanning from vertex 6 would
  // cover area outside the L; ear clipping covers exactly its 3 unit squares.
  WriteText(dir / "poly.obj",
            "v 0 0 0\nv 1 -0.8 0.5\nv 2 0 0\nv 1 0.8 0.5\n"
            "f 1/1/1 2/2/2 3/3/3 4/4/4\n"
            "v 0 0 5\nv 2 0 5\nv 2 1 5\nv 1 1 5\nv 1 2 5\nv 0 2 5\n"
            "f 9 10 5 6 7 8\n");
  const TriangleMesh m = ReadMesh(dir / "poly.obj", 1.0);
  ASSERT_EQ(m.NumTriangles(), 2 + 4);
  EXPECT_EQ(m.triangles[0], Eigen::Vector3i(0, 1, 3));
  EXPECT_EQ(m.triangles[1], Eigen::Vector3i(1, 2, 3));
  const std::vector<double> area = m.TriangleAreas();
  double l_area = 0;
  for (int t = 2; t < 6; ++t) {
    l_area += area[t];
    // Every triangle keeps the polygon's orientation (+z).
    const auto& tri = m.triangles[t];
    const Eigen::Vector3f n = (m.vertices[tri[1]] - m.vertices[tri[0]])
                                  .cross(m.vertices[tri[2]] - m.vertices[tri[0]]);
    EXPECT_GT(n.z(), 0) << "triangle " << t;
  }
  EXPECT_NEAR(l_area, 3.0, 1e-6);
}

TEST(Mesh, TransformAppendAndNormals) {
  TriangleMesh a;
  a.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  a.triangles = {{0, 1, 2}};
  TriangleMesh b = a;
  b.Transform(Rigid3::FromAxisAngle(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 2)));
  a.Append(b);
  ASSERT_EQ(a.NumTriangles(), 2);
  EXPECT_EQ(a.triangles[1], Eigen::Vector3i(3, 4, 5));
  EXPECT_FLOAT_EQ(a.vertices[4].z(), 2.0f);
  const auto n = a.VertexNormals();
  EXPECT_TRUE(n[0].isApprox(Eigen::Vector3f::UnitZ()));
  EXPECT_NEAR(a.SurfaceArea(), 1.0, 1e-9);
  a.Scale(0.5);
  EXPECT_NEAR(a.SurfaceArea(), 0.25, 1e-9);
}

std::string PlyHeader(const std::string& format, int vertices, int faces) {
  return "ply\nformat " + format + " 1.0\ncomment test\nelement vertex " +
         std::to_string(vertices) +
         "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n"
         "element face " +
         std::to_string(faces) +
         "\nproperty list uchar int vertex_indices\nproperty float quality\nend_header\n";
}

template <class T>
void Put(std::string* out, T value, bool big_endian) {
  char buf[sizeof(T)];
  std::memcpy(buf, &value, sizeof(T));
  if (big_endian) std::reverse(buf, buf + sizeof(T));
  out->append(buf, sizeof(T));
}

std::string BinaryPly(bool big, int face_index_2 = 2) {
  std::string s = PlyHeader(big ? "binary_big_endian" : "binary_little_endian", 4, 2);
  const float v[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  for (const auto& p : v) {
    for (float c : p) Put(&s, c, big);
    Put<uint8_t>(&s, 200, big);
  }
  Put<uint8_t>(&s, 3, big);
  for (int i : {0, 1, face_index_2}) Put<int32_t>(&s, i, big);
  Put(&s, 1.0f, big);
  Put<uint8_t>(&s, 3, big);
  for (int i : {0, 2, 3}) Put<int32_t>(&s, i, big);
  Put(&s, 1.0f, big);
  return s;
}

TEST(Mesh, ReadPlyAsciiAndBinary) {
  testing::ScratchDir dir;
  WriteText(dir / "a.ply",
            PlyHeader("ascii", 4, 1) + "0 0 0 1\n1 0 0 1\n1 1 0 1\n0 1 0 1\n4 0 1 2 3 0.5\n");
  const TriangleMesh a = ReadMesh(dir / "a.ply", 1.0);
  ASSERT_EQ(a.NumTriangles(), 2);
  EXPECT_EQ(a.triangles[1], Eigen::Vector3i(0, 2, 3));
  EXPECT_NEAR(a.SurfaceArea(), 1.0, 1e-6);
  for (bool big : {false, true}) {
    const auto path = dir / (big ? "be.ply" : "le.ply");
    WriteText(path, BinaryPly(big));
    const TriangleMesh m = ReadMesh(path, 1000.0);  // kilometres, why not
    ASSERT_EQ(m.NumVertices(), 4) << path;
    ASSERT_EQ(m.NumTriangles(), 2) << path;
    EXPECT_TRUE(m.vertices[2].isApprox(Eigen::Vector3f(1000, 1000, 0))) << path;
    EXPECT_EQ(m.triangles[1], Eigen::Vector3i(0, 2, 3));
  }
}

TEST(Mesh, BadFilesGiveErrorsNamingTheFile) {
  testing::ScratchDir dir;
  WriteText(dir / "range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
  ExpectErrorNamingFile(dir / "range.obj");
  WriteText(dir / "zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
  ExpectErrorNamingFile(dir / "zero.obj");
  WriteText(dir / "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
  ExpectErrorNamingFile(dir / "nan.obj");
  WriteText(dir / "truncated.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nv 1 1");
  ExpectErrorNamingFile(dir / "truncated.obj");
  WriteText(dir / "noface.obj", "v 0 0 0\n");
  ExpectErrorNamingFile(dir / "noface.obj");
  const std::string good = BinaryPly(false);
  WriteText(dir / "truncated.ply", good.substr(0, good.size() - 7));
  ExpectErrorNamingFile(dir / "truncated.ply");
  WriteText(dir / "header.ply", good.substr(0, 40));
  ExpectErrorNamingFile(dir / "header.ply");
  WriteText(dir / "range.ply", BinaryPly(false, 9));
  ExpectErrorNamingFile(dir / "range.ply");
  WriteText(dir / "nan.ply", PlyHeader("ascii", 3, 1) + "0 0 0 1\nnan 0 0 1\n0 1 0 1\n3 0 1 2 0\n");
  ExpectErrorNamingFile(dir / "nan.ply");
  WriteText(dir / "magic.ply", "PLY\n" + good.substr(4));
  ExpectErrorNamingFile(dir / "magic.ply");
  WriteText(dir / "mesh.stl", "solid x\n");
  ExpectErrorNamingFile(dir / "mesh.stl");
  ExpectErrorNamingFile(dir / "missing.obj");
}

TEST(Mesh, WriteObjRoundTrip) {
  testing::ScratchDir dir;
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {0.1f, 0, 0}, {0, 0.2f, 0.3f}};
  m.triangles = {{0, 1, 2}};
  WriteObj(dir / "m.obj", m);
  const TriangleMesh r = ReadMesh(dir / "m.obj", 1.0);
  ASSERT_EQ(r.NumTriangles(), 1);
  EXPECT_TRUE(r.vertices[2].isApprox(m.vertices[2]));
}

// A closed sphere: an octahedron subdivided 4 times and projected.
TriangleMesh Sphere(float radius) {
  TriangleMesh m;
  m.vertices = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  m.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                 {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  for (int level = 0; level < 4; ++level) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      m.vertices.push_back((m.vertices[a] + m.vertices[b]).normalized());
      return mid[key] = static_cast<int>(m.vertices.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& t : m.triangles) {
      const int ab = midpoint(t[0], t[1]), bc = midpoint(t[1], t[2]), ca = midpoint(t[2], t[0]);
      next.emplace_back(t[0], ab, ca);
      next.emplace_back(ab, t[1], bc);
      next.emplace_back(ca, bc, t[2]);
      next.emplace_back(ab, bc, ca);
    }
    m.triangles = next;
  }
  m.Scale(radius);
  return m;
}

TEST(Mesh, DistanceFieldOfASphere) {
  const TriangleMesh sphere = Sphere(0.08f);
  const MeshDistanceField f = MeshDistanceField::Build(sphere, 0.003, 0.04);
  // The polyhedron lies inside the sphere by at most r (1 - cos(edge angle / 2)) ~ 0.2 mm.
  for (const Eigen::Vector3f& p : {Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(0.05f, 0.01f, -0.02f),
                                   Eigen::Vector3f(0.09f, 0, 0), Eigen::Vector3f(0, -0.1f, 0.02f),
                                   Eigen::Vector3f(0.03f, 0.06f, 0.04f)}) {
    EXPECT_NEAR(f.SignedDistance(p), p.norm() - 0.08f, 0.0012f) << p.transpose();
  }
  // Outside the grid the distance keeps growing.
  EXPECT_NEAR(f.SignedDistance(Eigen::Vector3f(0.5f, 0, 0)), 0.42f, 0.003f);
  const Eigen::Vector3f g = f.Gradient(Eigen::Vector3f(0.06f, 0.05f, 0));
  EXPECT_GT(g.dot(Eigen::Vector3f(0.06f, 0.05f, 0).normalized()), 0.99f);
}

TEST(Mesh, ClosestPointOnTriangle) {
  const Eigen::Vector3f a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  EXPECT_TRUE(
      ClosestPointOnTriangle({0.2f, 0.2f, 1}, a, b, c).isApprox(Eigen::Vector3f(0.2f, 0.2f, 0)));
  EXPECT_TRUE(ClosestPointOnTriangle({-1, -1, 0}, a, b, c).isApprox(a));
  EXPECT_TRUE(ClosestPointOnTriangle({2, -1, 0}, a, b, c).isApprox(b));
  EXPECT_TRUE(ClosestPointOnTriangle({1, 1, 0}, a, b, c).isApprox(Eigen::Vector3f(0.5f, 0.5f, 0)));
}

TEST(Mesh, ReadsTheSharedHeads) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  const auto data = testing::SharedDataDir();
  struct Case {
    const char* file;
    int64_t vertices, triangles;
  };
  // Counts from the files' own records (wig_head.obj has 1024 faces, mostly quads).
  for (const Case& c : {Case{"heads/sintel.obj", 3046, 5952}, Case{"heads/wig_head.obj", 964, 1920},
                        Case{"hair/Bangs_head.ply", 3943, 7694}}) {
    const auto path = data / c.file;
    if (!std::filesystem::exists(path)) {
      ADD_FAILURE() << path << " is missing";
      continue;
    }
    const TriangleMesh m = ReadMesh(path, 0.01);
    EXPECT_EQ(m.NumVertices(), c.vertices) << c.file;
    EXPECT_EQ(m.NumTriangles(), c.triangles) << c.file;
    EXPECT_GT(m.SurfaceArea(), 0) << c.file;
  }
  // ruby_head.obj: quads and n-gons (up to 22 sides) in f v/vt/vn form. Each
  // n-gon becomes n - 2 triangles covering its area once (a fan of a concave
  // polygon would cover more), with the polygon's orientation.
  {
    const auto path = data / "heads/ruby_head.obj";
    const std::string text = ReadFileBytes(path);
    int64_t expected = 0;
    double polygon_area = 0;
    std::vector<Eigen::Vector3d> v;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
      std::istringstream ls(line);
      std::string tag;
      ls >> tag;
      if (tag == "v") {
        Eigen::Vector3d p;
        ls >> p.x() >> p.y() >> p.z();
        v.push_back(p);
      } else if (tag == "f") {
        std::vector<int> idx;
        std::string t;
        while (ls >> t) idx.push_back(std::stoi(t.substr(0, t.find('/'))) - 1);
        expected += static_cast<int64_t>(idx.size()) - 2;
        Eigen::Vector3d newell = Eigen::Vector3d::Zero();
        for (size_t i = 0; i < idx.size(); ++i)
          newell += v[idx[i]].cross(v[idx[(i + 1) % idx.size()]]);
        polygon_area += 0.5 * newell.norm();
      }
    }
    const TriangleMesh ruby = ReadMesh(path, 1.0);
    EXPECT_EQ(ruby.NumVertices(), 17892);
    EXPECT_EQ(ruby.NumTriangles(), expected);
    EXPECT_NEAR(ruby.SurfaceArea() / polygon_area, 1.0, 0.01);
  }
  // sintel.obj is in centimetres: the head is ~16 cm wide at its top.
  const TriangleMesh sintel = ReadMesh(data / "heads/sintel.obj", 0.01);
  EXPECT_NEAR(sintel.Bounds().max().y(), 0.455f, 0.001f);
}

}  // namespace
}  // namespace hairlab
