// The interactive 3D view of a reconstruction report (eval/report.h): the
// guide strands coloured by their per-point error (eval/point_errors.h), and
// toggles for the true strands, each sensor's aligned point cloud and the
// head, with orbit controls. It draws with three.js from Debian's libjs-three
// (three.min.js and examples/js/controls/OrbitControls.js, the UMD builds),
// inlined, so the report stays one file that opens offline.
//
// What is embedded, and how it is shrunk (the page says the same):
// - positions quantised to 16 bits per axis over each layer's bounding box
//   (a 0.3 m box: 5 um steps), per-point errors to 0.01 mm;
// - the guides whole (the errors file's points, else guides.hair);
// - the true strands subsampled: every k-th strand (k chosen so that at most
//   `max_true_points` remain) resampled every `true_step_mm`;
// - the child strands (strands.hair) every k-th strand, their points as
//   stored, at most `max_child_points`;
// - each cloud (clouds/<sensor>.ply) every k-th point, at most
//   `max_cloud_points`; the head (the capture's truth/head.obj) whole.
//
// After its first frame the canvas carries `data-drawn-vertices` (the vertices
// of the visible layers just drawn: index count of indexed geometry, else the
// position count) and `data-drawn-pixels` (pixels that differ from the
// background), updated at every frame, so a headless browser can check that
// something was drawn.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "core/json_io.h"

namespace hairlab {

struct View3dOptions {
  bool enabled = true;
  // Debian's libjs-three (bookworm: r111).
  std::filesystem::path three_dir = "/usr/share/javascript/three";
  int64_t max_true_points = 250000;   // true strands' points after subsampling (~1.5 MB)
  double true_step_mm = 2.0;          // resampling of the shown true strands
  int64_t max_child_points = 250000;  // child strands' points after subsampling, as the truth's
  int64_t max_cloud_points = 100000;  // per sensor (~0.6 MB each)
  double max_error_mm = 4.0;          // colour scale's top: the largest match distance

  void Check() const;
};

struct View3dInputs {
  std::filesystem::path recon_dir;   // guides.hair, clouds/*.ply
  std::filesystem::path errors_ply;  // empty: guides uncoloured
  std::filesystem::path capture;     // empty: no true strands, no head
};

// An HTML fragment (a section with the canvas, the toggles and the scripts).
// Throws Error naming the file when three.js is missing or an input is bad.
std::string View3dHtml(const View3dInputs& inputs, const View3dOptions& options);

}  // namespace hairlab
