// How hard a synthetic capture is to reconstruct, measured on its truth: the
// incoherence of the true orientation map (DESIGN.md "Benchmark splits,
// presets, difficulty"; `hairlab info CAPTURE --json` reports it per sensor).
//
// Incoherence: the median, over the true hair pixels of a colour image, of the
// undirected angle between the true orientation and its local mean, a
// doubled-angle (cos 2θ, sin 2θ) Gaussian smoothing of sigma_px over the hair
// pixels only (pixels off the hair weigh nothing). A field of parallel strands
// measures ~0°; procedural wigs of combed ribbons measure 0.2-0.3°; real
// artist-made hairstyles 2.0-6.5°, where neighbouring fibres cross at small
// angles, layers lie across one another and wisps sweep. The paper's Gabor
// filter (Section 4) pools orientation over a similar neighbourhood, so this is
// the share of the field that a smoothing estimator cannot get right.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace hairlab {

struct Incoherence {
  std::optional<double> median_deg;  // null: no hair pixel
  int64_t hair_pixels = 0;           // pixels the median is over
};

// `orientation`: CV_32FC1 radians (any range, NaN off hair); `hair_mask`:
// CV_8UC1 (>= 128 = hair) or empty (every finite orientation is hair). A hair
// pixel is one on the mask with a finite orientation. sigma_px > 0.
Incoherence OrientationIncoherence(const cv::Mat& orientation, const cv::Mat& hair_mask,
                                   double sigma_px = 2.0);

struct SensorIncoherence {
  std::string sensor;
  Incoherence incoherence;
};

// The incoherence of every sensor's truth (truth/<sensor>/orientation.exr and
// hair_mask.png) of a capture folder; empty when the capture has no truth.
std::vector<SensorIncoherence> CaptureIncoherence(const std::filesystem::path& capture_dir,
                                                  double sigma_px = 2.0);

}  // namespace hairlab
