// The paper's Section 4 for one sensor: head localisation (recon/head.h),
// hair mask, Gabor orientation field
// (Fig. 2), Hong et al. enhancement (Fig. 3), thinning and tracing (Fig. 4),
// segments of 10 control points and grow-and-connect (Fig. 5), then the
// streamline stage (recon/streamlines.h) that prepares the lift's input.
//
// Takes a sensor and its frames (a real capture's as well as a simulated
// one's: nothing here reads truth); gives every intermediate image and the 2D
// strands in color-pixel coordinates, with one typed summary per stage.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/capture.h"
#include "core/options.h"
#include "core/sensor.h"
#include "core/stage.h"
#include "core/strands2d.h"
#include "recon/enhance.h"
#include "recon/grow2d.h"
#include "recon/hair_mask.h"
#include "recon/head.h"
#include "recon/orientation.h"
#include "recon/segments.h"
#include "recon/streamlines.h"
#include "recon/trace.h"

namespace hairlab {

struct Options2D {
  HeadLocatorOptions head;
  MaskOptions mask;
  OrientationOptions orientation;
  EnhanceOptions enhance;
  TraceOptions trace;
  SegmentOptions segments;
  Grow2DOptions grow2d;
  StreamlineOptions streamlines;

  template <class V>
  void Fields(V& v) {
    v("head", head);
    v("mask", mask);
    v("orientation", orientation);
    v("enhance", enhance);
    v("trace", trace);
    v("segments", segments);
    v("grow2d", grow2d);
    v("streamlines", streamlines);
  }
};

// The 2D stages' summaries of one sensor (summed over sensors with
// SumSummaries; see core/stage.h).
struct Summary2D {
  HeadSummary head;
  MaskSummary mask;
  OrientationSummary orientation;
  EnhanceSummary enhance;
  TraceSummary trace;
  SegmentsSummary segments;
  Grow2DSummary grow2d;
  StreamlineSummary streamlines;

  template <class V>
  void Fields(V& v) {
    v("head", head);
    v("mask", mask);
    v("orientation", orientation);
    v("enhance", enhance);
    v("trace", trace);
    v("segments", segments);
    v("grow2d", grow2d);
    v("streamlines", streamlines);
  }
  double Seconds() const;  // over the stages
};

struct Inputs2D {
  const Sensor& sensor;
  const SensorFrames& frames;
  // The head already found (and agreed between views: AgreeOnHead) with its
  // summary; nullptr: RunPipeline2D finds it in this view alone.
  const HeadLocation* head = nullptr;
  const HeadSummary* head_summary = nullptr;
  // When given: every join grow2d considered, with its cues (JoinCandidate;
  // the depth cues from the depth image mapped to color pixels).
  std::vector<JoinCandidate>* candidates = nullptr;
};

struct View2D {
  std::string sensor;
  HeadLocation head;      // the head localisation (found, reason, where)
  cv::Mat mask;         // CV_8UC1 color size, 255 = hair
  cv::Mat orientation;  // CV_32FC1 radians [0, pi), NaN off the mask
  cv::Mat confidence;   // CV_32FC1
  cv::Mat response;     // CV_32FC1 max Gabor response (paper Fig. 2)
  cv::Mat enhanced;     // CV_8UC1 (Fig. 3)
  cv::Mat skeleton;     // CV_8UC1 (Fig. 4)
  Strands2D strands;    // segments + joined strands, color-pixel coordinates
  Strands2D streamlines;  // the lift's input: the strands' pieces, then the streamlines
  Summary2D summary;
};

View2D RunPipeline2D(const Inputs2D& inputs, const Options2D& options);

// <dir>/orientation.exr, confidence.exr, mask.png, strands2d.json,
// streamlines2d.json; with figures also
// <dir>/figures/fig2_gabor_response.png, fig3_enhanced.png, fig4_segments.png, fig5_strands.png.
// `metrics_only`: the three files the evaluation reads (orientation, mask, strands2d).
void WriteView2D(const View2D& view, const SensorFrames& frames, const std::filesystem::path& dir,
                 bool figures, bool metrics_only);

// The figures alone (BGR images), for WriteView2D and for people.
cv::Mat Figure2Response(const View2D& view);
cv::Mat Figure3Enhanced(const View2D& view);
cv::Mat Figure4Segments(const View2D& view);
cv::Mat Figure5Strands(const View2D& view, const cv::Mat& color);

}  // namespace hairlab
