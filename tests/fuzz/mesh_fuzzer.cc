// libFuzzer harness for the mesh readers (sim/mesh.h): ReadMesh on a file
// whose extension, HAIRLAB_FUZZ_EXTENSION (".obj" or ".ply"), picks the reader.
// A mesh that reads has every index in range and every vertex finite
// (TriangleMesh::Validate), and the quantities the head model derives from it
// (bounds, areas, one normal per vertex) are computed under the sanitizers.
#include <cstdlib>
#include <string>

#include "core/error.h"
#include "sim/mesh.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace hairlab;
  const auto path = fuzz::WriteInputWithExtension(data, size);
  TriangleMesh mesh;
  try {
    mesh = ReadMesh(path, 0.001);
  } catch (const Error&) {
    return 0;
  }
  try {
    mesh.Validate(path.string());
  } catch (const Error&) {
    std::abort();
  }
  // Not checked for finiteness: areas of triangles with coordinates near
  // FLT_MAX overflow, which is arithmetic, not a reader bug.
  volatile double area = mesh.SurfaceArea();
  (void)area;
  const auto normals = mesh.VertexNormals();
  if (normals.size() != mesh.vertices.size()) std::abort();
  (void)mesh.Bounds();
  return 0;
}
