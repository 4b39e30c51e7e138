// libFuzzer harness for capture.json (core/capture.h) and the rig files that
// replace its poses (core/sensor.h: truth/rig.json, `calibrate --out`,
// `reconstruct --rig`). The input is parsed as both; what reads must write
// back and read again to the same JSON, and its cameras must take a pixel
// to a ray and back without a sanitizer report.
#include <cstdlib>
#include <string>

#include "core/capture.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/sensor.h"
#include "tests/fuzz/fuzz_input.h"

namespace {

using namespace hairlab;

void ExerciseCamera(const CameraModel& camera) {
  const double w = camera.width, h = camera.height;
  for (const Eigen::Vector2d& px : {Eigen::Vector2d(0, 0), Eigen::Vector2d(w - 1, h - 1),
                                   Eigen::Vector2d(0.5 * w, 0.5 * h)}) {
    volatile double sink = camera.Project(camera.PixelToRay(px)).sum();
    (void)sink;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  Json j;
  try {
    j = ParseJson(std::string(fuzz::AsText(data, size)), "capture.json");
  } catch (const Error&) {
    return 0;
  }
  try {
    const CaptureInfo info = CaptureInfoFromJson(j, "capture.json");
    const Json again = CaptureInfoToJson(info);
    CaptureInfo reread;
    try {
      reread = CaptureInfoFromJson(again, "capture.json (written back)");
    } catch (const Error&) {
      std::abort();  // hairlab wrote a capture.json it cannot read
    }
    if (CaptureInfoToJson(reread) != again) std::abort();
    for (const Sensor& s : info.sensors) {
      ExerciseCamera(s.depth_camera);
      ExerciseCamera(s.color_camera);
    }
  } catch (const Error&) {
  }
  try {
    const RigPoses rig = RigPosesFromJson(j, "rig.json");
    const Json again = RigPosesToJson(rig);
    try {
      if (RigPosesToJson(RigPosesFromJson(again, "rig.json (written back)")) != again) std::abort();
    } catch (const Error&) {
      std::abort();
    }
  } catch (const Error&) {
  }
  return 0;
}
