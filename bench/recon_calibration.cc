// Time to calibrate a rig of three sensors from a dozen board views
// (Section 3 of the paper): detection in 72 camera images, spanning tree, joint solve and
// depth offsets (with the board-plane depth in the solve, and without), on analytically rendered
// views (recon/calibration_synth_testing.h, rendered once, outside the timing). Reports the
// reprojection RMS and the pose error against the rendering's truth as counters.
#include <benchmark/benchmark.h>

#include "recon/calibration_synth_testing.h"
#include "recon/rig_calibration.h"

namespace hairlab {
namespace {

const calib_testing::SynthRig& Rig12() {
  static const calib_testing::SynthRig rig =
      calib_testing::MakeSynthRig(ParseBoardSpec("5x7x0.030"), 12);
  return rig;
}

void BM_CalibrateThreeSensorsTwelveViews(benchmark::State& state) {
  const BoardSpec board = ParseBoardSpec("5x7x0.030");
  const auto& rig = Rig12();
  CalibrationResult result;
  CalibrationOptions options;
  options.depth_plane = state.range(0) != 0;
  for (auto _ : state) {
    result = CalibrateRig(rig.recorded, rig.views, board, options);
    benchmark::DoNotOptimize(result);
  }
  double worst_deg = 0, worst_mm = 0, worst_offset_mm = 0;
  for (const Sensor& t : rig.truth) {
    const SensorPose& p = result.rig.sensors.at(t.name);
    worst_deg =
        std::max(worst_deg, RotationDistance(p.world_from_depth, t.world_from_depth) * 180 / M_PI);
    worst_mm =
        std::max(worst_mm, TranslationDistance(p.world_from_depth, t.world_from_depth) * 1e3);
    worst_offset_mm = std::max(worst_offset_mm, std::abs(p.depth_offset_mm - t.depth_offset_mm));
  }
  state.counters["rms_px"] = result.summary.rms_px;
  state.counters["detect_s"] = result.summary.detect_seconds;
  state.counters["solve_s"] = result.summary.solve_seconds;
  state.counters["pose_err_deg"] = worst_deg;
  state.counters["pose_err_mm"] = worst_mm;
  state.counters["offset_err_mm"] = worst_offset_mm;
  for (const auto& s : result.summary.sensors) {
    state.counters[s.name + "_ir_rms_px"] = s.ir_rms_px;
    state.counters[s.name + "_color_rms_px"] = s.color_rms_px;
  }
}
// Arg: CalibrationOptions::depth_plane (1 = the default, 0 = corners alone).
BENCHMARK(BM_CalibrateThreeSensorsTwelveViews)
    ->ArgName("depth_plane")
    ->Arg(1)
    ->Arg(0)
    ->Unit(benchmark::kSecond)
    ->Iterations(1);

}  // namespace
}  // namespace hairlab
