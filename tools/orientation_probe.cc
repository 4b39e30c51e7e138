// orientation_probe CAPTURE [--recon RECON] [--config F] [--set K=V ...]
// [--images DIR]: the orientation stage alone against the capture's true
// orientation, per view, in seconds instead of a reconstruction's minutes.
//
// Each view's colour image goes through recon's ComputeOrientationField with
// the options given (`orientation.*`, and every other key a config may hold),
// inside a mask: the true hair mask by default, or RECON/<sensor>/mask.png
// (the reconstruction's computed mask, so the numbers are `evaluate`'s
// `views.<sensor>.orientation_error_deg`). The error is the undirected angle
// (mod 180 deg, eval's OrientationDifferenceDeg) on true-hair pixels where
// both orientations are defined, as eval/metrics2d.cc counts it. Printed per view: pixels, median, mean, share
// under 10 deg, 90th percentile, and the median split by the field's own
// confidence (lower and upper half), which says whether the errors sit where
// the field knows it is unsure. With --images, DIR/<sensor>_error.png shows
// the error (black 0, white >= 45 deg) and DIR/<sensor>_field.png the
// estimated and the true orientation side by side as hues; with --zoom X Y W
// H, DIR/<sensor>_zoom.png enlarges that box of the colour image, the true
// orientation (top), the estimated one and the error (bottom).
//
// A diagnostic for a person: it reads ground truth.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/imgproc.hpp>

#include "core/capture.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/math.h"
#include "core/options.h"
#include "core/truth.h"
#include "eval/metrics2d.h"
#include "recon/orientation.h"
#include "recon/reconstruct.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

constexpr double kPi = M_PI;

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

// An orientation image as hues (0..pi -> 0..180), black where undefined.
cv::Mat Hues(const cv::Mat& orientation, const cv::Mat& mask) {
  cv::Mat hsv(orientation.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  for (int y = 0; y < orientation.rows; ++y)
    for (int x = 0; x < orientation.cols; ++x) {
      const float t = orientation.at<float>(y, x);
      if (!mask.at<uchar>(y, x) || !std::isfinite(t)) continue;
      hsv.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(std::clamp(Degrees(t), 0.0, 179.0)),
                                          255, 255);
    }
  cv::Mat bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  return bgr;
}

// The true orientation averaged (as doubled-angle vectors) over a Gaussian
// window of `sigma` px inside the true mask: the best a field that pools at
// that scale could do.
cv::Mat SmoothedTruth(const cv::Mat& orientation, const cv::Mat& mask, double sigma) {
  cv::Mat c2(orientation.size(), CV_32F, cv::Scalar(0)), s2 = c2.clone();
  for (int y = 0; y < orientation.rows; ++y)
    for (int x = 0; x < orientation.cols; ++x) {
      const float t = orientation.at<float>(y, x);
      if (!mask.at<uchar>(y, x) || !std::isfinite(t)) continue;
      c2.at<float>(y, x) = std::cos(2 * t);
      s2.at<float>(y, x) = std::sin(2 * t);
    }
  cv::GaussianBlur(c2, c2, cv::Size(), sigma);
  cv::GaussianBlur(s2, s2, cv::Size(), sigma);
  cv::Mat out(orientation.size(), CV_32F, cv::Scalar(std::nan("")));
  for (int y = 0; y < orientation.rows; ++y)
    for (int x = 0; x < orientation.cols; ++x) {
      if (!mask.at<uchar>(y, x)) continue;
      double t = 0.5 * std::atan2(s2.at<float>(y, x), c2.at<float>(y, x));
      if (t < 0) t += kPi;
      out.at<float>(y, x) = static_cast<float>(t);
    }
  return out;
}

struct Zoom {
  std::vector<int> box;  // X Y W H in colour pixels; empty: no zoom image
  double scale = 4;
};

void Run(const fs::path& capture, const std::string& recon, const ReconstructOptions& options,
         const std::string& images, const Zoom& zoom, double truth_sigma) {
  const CaptureInfo info = ReadCaptureInfo(capture);
  HAIRLAB_CHECK(HasTruth(capture), capture.string(), " has no truth/ folder (a simulated capture is needed)");
  if (!images.empty()) fs::create_directories(images);
  std::printf("%-8s %9s %8s %8s %8s %8s %10s %10s %7s\n", "view", "pixels", "median", "mean",
              "<10deg", "p90", "med lo-c", "med hi-c", "sec");
  for (const Sensor& sensor : info.sensors) {
    const SensorFrames frames = ReadSensorFrames(capture, sensor);
    const TruthSensorImages truth = ReadTruthSensor(capture / "truth", sensor);
    cv::Mat mask = truth.hair_mask;
    if (!recon.empty()) {
      mask = ReadMask8(fs::path(recon) / sensor.name / "mask.png",
                       {frames.color.cols, frames.color.rows});
    }
    const auto t0 = std::chrono::steady_clock::now();
    OrientationField field;
    if (truth_sigma > 0) {
      field.orientation = SmoothedTruth(truth.orientation, truth.hair_mask, truth_sigma);
      field.confidence = cv::Mat(mask.size(), CV_32F, cv::Scalar(1));
    } else {
      field = ComputeOrientationField(GreyFloat(frames.color), mask, options.stages2d.orientation);

    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::vector<double> errors, conf;
    cv::Mat error_image(mask.size(), CV_8UC1, cv::Scalar(0));
    for (int y = 0; y < mask.rows; ++y)
      for (int x = 0; x < mask.cols; ++x) {
        if (!truth.hair_mask.at<uchar>(y, x)) continue;
        const float t = truth.orientation.at<float>(y, x), e = field.orientation.at<float>(y, x);
        if (!std::isfinite(t) || !std::isfinite(e)) continue;
        const double d = OrientationDifferenceDeg(t, e);
        errors.push_back(d);
        conf.push_back(field.confidence.at<float>(y, x));
        error_image.at<uchar>(y, x) = static_cast<uchar>(std::min(255.0, d / 45.0 * 255.0));
      }
    double mean = 0, below = 0;
    for (double e : errors) {
      mean += e;
      below += e < 10.0;
    }
    const double n = std::max<size_t>(1, errors.size());
    const double c_median = Median(conf);
    std::vector<double> lo, hi;
    for (size_t i = 0; i < errors.size(); ++i) (conf[i] < c_median ? lo : hi).push_back(errors[i]);
    std::printf("%-8s %9zu %8.2f %8.2f %8.3f %8.2f %10.2f %10.2f %7.2f\n", sensor.name.c_str(),
                errors.size(), Median(errors), mean / n, below / n, Percentile(errors, 0.9),
                Median(lo), Median(hi), seconds);
    if (!images.empty()) {
      WritePng(fs::path(images) / (sensor.name + "_error.png"), error_image);
      cv::Mat both;
      cv::hconcat(Hues(field.orientation, truth.hair_mask), Hues(truth.orientation, truth.hair_mask),
                  both);
      WritePng(fs::path(images) / (sensor.name + "_field.png"), both);
      if (zoom.box.size() == 4) {
        const cv::Rect r = cv::Rect(zoom.box[0], zoom.box[1], zoom.box[2], zoom.box[3]) &
                           cv::Rect(0, 0, mask.cols, mask.rows);
        HAIRLAB_CHECK(!r.empty(), "--zoom: the box lies outside the ", mask.cols, "x", mask.rows,
                      " colour image");
        cv::Mat err3;
        cv::cvtColor(error_image, err3, cv::COLOR_GRAY2BGR);
        cv::Mat row1, row2, stack;
        cv::hconcat(frames.color(r), Hues(truth.orientation, truth.hair_mask)(r), row1);
        cv::hconcat(Hues(field.orientation, truth.hair_mask)(r), err3(r), row2);
        cv::vconcat(row1, row2, stack);
        cv::resize(stack, stack, cv::Size(), zoom.scale, zoom.scale,
                   zoom.scale < 1 ? cv::INTER_AREA : cv::INTER_NEAREST);
        WritePng(fs::path(images) / (sensor.name + "_zoom.png"), stack);
      }
    }
  }
}

}  // namespace
}  // namespace hairlab

int main(int argc, char** argv) {
  CLI::App app(
      "The orientation stage alone against a simulated capture's true orientation, per view: "
      "median, mean, share under 10 deg, 90th percentile, and the median in the field's lower "
      "and upper confidence half.");
  std::string capture, recon, images;
  std::vector<std::string> configs, sets;
  app.add_option("CAPTURE", capture, "simulated capture folder")->required()->check(CLI::ExistingDirectory);
  app.add_option("--recon", recon, "reconstruction folder: use its <sensor>/mask.png (default: the true mask)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--config", configs, "reconstruct config JSON (repeatable; e.g. configs/paper.json)")
      ->check(CLI::ExistingFile);
  app.add_option("--set", sets, "one option, dotted.key=value (repeatable; e.g. orientation.pool_sigma_px=8)");
  app.add_option("--images", images, "write <sensor>_error.png and <sensor>_field.png here");
  hairlab::Zoom zoom;
  app.add_option("--zoom", zoom.box,
                 "X Y W H: also write <sensor>_zoom.png, that box of the colour image, the true "
                 "and the estimated orientation and the error, enlarged")
      ->expected(4);
  double truth_sigma = 0;
  app.add_option("--truth-sigma", truth_sigma,
                 "score the true orientation smoothed over this Gaussian sigma, px, instead of "
                 "the estimate: the floor of a field pooled at that scale")
      ->check(CLI::Range(0.0, 100.0));
  app.add_option("--zoom-scale", zoom.scale, "enlargement of --zoom")->check(CLI::Range(0.1, 16.0));
  CLI11_PARSE(app, argc, argv);
  try {
    hairlab::ReconstructOptions options;
    hairlab::ResolveOptions(&options, configs, sets);

    hairlab::Run(capture, recon, options, images, zoom, truth_sigma);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
