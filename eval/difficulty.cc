#include "eval/difficulty.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/capture.h"
#include "core/error.h"
#include "core/math.h"
#include "core/truth.h"
#include "eval/metrics2d.h"

namespace fs = std::filesystem;

namespace hairlab {

Incoherence OrientationIncoherence(const cv::Mat& orientation, const cv::Mat& hair_mask,
                                   double sigma_px) {
  HAIRLAB_CHECK(orientation.type() == CV_32FC1, "incoherence: orientation must be CV_32FC1");
  HAIRLAB_CHECK(hair_mask.empty() || (hair_mask.type() == CV_8UC1 &&
                                      hair_mask.size() == orientation.size()),
                "incoherence: hair mask must be CV_8UC1 of the orientation's size ",
                orientation.cols, "x", orientation.rows);
  HAIRLAB_CHECK(std::isfinite(sigma_px) && sigma_px > 0,
                "incoherence: sigma_px must be positive, got ", sigma_px);
  cv::Mat c(orientation.size(), CV_32FC1, cv::Scalar(0));
  cv::Mat s(orientation.size(), CV_32FC1, cv::Scalar(0));
  Incoherence out;
  for (int y = 0; y < orientation.rows; ++y) {
    const float* o = orientation.ptr<float>(y);
    const uint8_t* m = hair_mask.empty() ? nullptr : hair_mask.ptr<uint8_t>(y);
    float* cr = c.ptr<float>(y);
    float* sr = s.ptr<float>(y);
    for (int x = 0; x < orientation.cols; ++x) {
      if (!std::isfinite(o[x]) || (m && m[x] < 128)) continue;
      cr[x] = std::cos(2 * o[x]);
      sr[x] = std::sin(2 * o[x]);
      ++out.hair_pixels;
    }
  }
  if (out.hair_pixels == 0) return out;
  // Zero outside the image: no hair there.
  cv::GaussianBlur(c, c, cv::Size(0, 0), sigma_px, sigma_px, cv::BORDER_CONSTANT);
  cv::GaussianBlur(s, s, cv::Size(0, 0), sigma_px, sigma_px, cv::BORDER_CONSTANT);
  std::vector<float> angles;
  angles.reserve(out.hair_pixels);
  for (int y = 0; y < orientation.rows; ++y) {
    const float* o = orientation.ptr<float>(y);
    const uint8_t* m = hair_mask.empty() ? nullptr : hair_mask.ptr<uint8_t>(y);
    const float* cr = c.ptr<float>(y);
    const float* sr = s.ptr<float>(y);
    for (int x = 0; x < orientation.cols; ++x) {
      if (!std::isfinite(o[x]) || (m && m[x] < 128)) continue;
      const double mean = 0.5 * std::atan2(sr[x], cr[x]);
      angles.push_back(static_cast<float>(OrientationDifferenceDeg(o[x], mean)));
    }
  }
  out.median_deg = Median(std::move(angles));
  return out;
}

std::vector<SensorIncoherence> CaptureIncoherence(const fs::path& capture_dir, double sigma_px) {
  std::vector<SensorIncoherence> out;
  if (!HasTruth(capture_dir)) return out;
  const CaptureInfo info = ReadCaptureInfo(capture_dir);
  for (const Sensor& sensor : info.sensors) {
    const TruthSensorImages t = ReadTruthSensor(capture_dir / "truth", sensor);
    out.push_back({sensor.name, OrientationIncoherence(t.orientation, t.hair_mask, sigma_px)});
  }
  return out;
}

}  // namespace hairlab
