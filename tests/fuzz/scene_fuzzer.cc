// libFuzzer harness for scene files (sim/scene.h): LoadScene reads a scene
// strictly and checks every option; a scene that loads must then build its
// rig (sensor placements, Kinect v2 cameras, the calibration error it writes)
// and its board corners without a sanitizer report. Rendering is not run:
// its cost grows with the scene, not with the file.
#include <string>

#include "core/error.h"
#include "sim/scene.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace hairlab;
  const auto path = fuzz::WriteInput(data, size, "scene.json");
  try {
    const Scene scene = LoadScene(path);
    const auto rig = BuildRig(scene.options);
    (void)rig;
    (void)BoardCorners(scene.options.board);
  } catch (const Error&) {
  }
  return 0;
}
