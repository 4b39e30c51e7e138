// The Gabor orientation field on a 1080p view (10, 32 and 180 orientations
// for the bins alone): the default kernel at full
// resolution, and the twice-as-large kernel at half resolution (the cheaper
// setting, `half_resolution` below), side by side with the plain OpenCV bank
// (getGaborKernel + filter2D over the whole image, ~0.45 s here).
// The view: a hair-like flow field (thin bright strands on dark) filling a
// head-sized region (~430 x 640 px, as the simulator's default capture at
// 0.8 m), the rest flat wall.
#include <cmath>

#include <benchmark/benchmark.h>
#include <opencv2/imgproc.hpp>

#include "recon/orientation.h"

namespace {

struct View {
  cv::Mat grey;
  cv::Mat mask;
};

const View& TestView() {
  static const View v = [] {
    View out;
    out.grey = cv::Mat(1080, 1920, CV_32F, cv::Scalar(0.6f));
    out.mask = cv::Mat::zeros(1080, 1920, CV_8U);
    cv::ellipse(out.mask, {960, 560}, {215, 320}, 0, 0, 360, 255, -1);
    cv::RNG rng(3);
    for (int y = 0; y < 1080; ++y)
      for (int x = 0; x < 1920; ++x) {
        if (!out.mask.at<uchar>(y, x)) continue;
        const double a = std::atan2(x - 960.0, y - 200.0);
        const double s = 0.5 + 0.5 * std::cos(a * 300.0 / 2.0 + 0.3 * std::sin(y / 30.0));
        out.grey.at<float>(y, x) = static_cast<float>(0.2 + 0.3 * s + 0.03 * rng.gaussian(1.0));
      }
    return out;
  }();
  return v;
}

void BM_GaborField(benchmark::State& state, bool continuous, bool masked, bool quadrature,
                   bool half_resolution = false) {
  const View& v = TestView();
  hairlab::OrientationOptions o;
  if (half_resolution) {
    o.sigma_px = 3.2;
    o.lambda_px = 8.0;
    o.gamma = 0.75;
    o.downsample = 2;
  }
  o.num_orientations = static_cast<int>(state.range(0));
  o.continuous = continuous;
  o.quadrature = quadrature;
  for (auto _ : state) {
    auto f = hairlab::ComputeOrientationField(v.grey, masked ? v.mask : cv::Mat(), o);
    benchmark::DoNotOptimize(f.orientation.data);
  }
  state.counters["mask_px"] = masked ? cv::countNonZero(v.mask) : v.grey.total();
}

void BM_OpenCVBank(benchmark::State& state) {
  const View& v = TestView();
  hairlab::OrientationOptions o;
  o.num_orientations = static_cast<int>(state.range(0));
  for (auto _ : state) {
    auto f = hairlab::ReferenceGaborBank(v.grey, o);
    benchmark::DoNotOptimize(f.orientation.data);
  }
}

BENCHMARK_CAPTURE(BM_GaborField, bins_masked, false, true, true)->Arg(10)->Arg(32)->Arg(180)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_GaborField, continuous_masked, true, true, true)->Arg(10)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_GaborField, continuous_masked_half_resolution, true, true, true, true)->Arg(10)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_GaborField, bins_masked_even_only, false, true, false)->Arg(10)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_GaborField, bins_whole_image, false, false, true)->Arg(10)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_OpenCVBank)->Arg(10)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
