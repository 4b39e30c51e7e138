// sim_wisps: diagnostics of the simulated wisps against the 2D pipeline, for a
// person (they read a simulated capture's truth; not benchmarks). One
// subcommand each (`build/tools/sim_wisps SUBCOMMAND --help`):
//   purity CAPTURE      are the simulated wisps visible as wisps in the color
//                       image, so that "a 2D connection joins two segments of
//                       the same wisp" (eval/metrics2d.cc) can be right or
//                       wrong? Per sensor:
//     - run: the median run length (pixels) of one wisp id along image rows
//       and along image columns, over true hair pixels;
//     - purity: paths of --len pixels traced along the true 2D orientation
//       field from a grid of starting pixels; the share of a path's pixels in
//       its most frequent wisp (mean over paths), and the mean number of
//       distinct strands;
//     - oracle: two adjacent such paths (2 * len pixels traced, cut in two),
//       each labelled like eval labels a segment (the wisp of its most
//       frequent strand id); the share of pairs with the same wisp: the
//       connection score of a perfect tracer that joins pieces of one true
//       curve, the best a 2D grow-and-connect can do on this capture.
//   joins, joinclass    the 2D connections of a reconstruction, scored as eval
//                       scores them, binned by cue or put in classes;
//   cues, segcues       the candidate joins and the segments with their cues;
//   showseg             crops of impure segments;
//   maskeval, maskcues, maskdiff   the computed hair mask against the truth;
//   crop                a PNG crop of an image.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/capture.h"
#include "core/strands2d.h"
#include "core/error.h"
#include "core/truth.h"
#include "core/image_io.h"
#include "core/options.h"
#include "core/stage.h"
#include "eval/metrics2d.h"
#include "recon/hair_mask.h"
#include "recon/pipeline2d.h"

namespace hairlab {
namespace {

struct Path {
  std::vector<uint32_t> strands;  // per pixel visited (kNoStrand skipped)
};

// Traces up to `len` distinct pixels from (x0, y0) along the orientation field,
// keeping the sign of the direction consistent (the first step goes along +dir
// given by `sign`). Stops off hair.
Path Trace(const cv::Mat& orientation, const cv::Mat& ids, double x0, double y0, int len,
           double sign) {
  Path path;
  double x = x0, y = y0;
  double px = std::cos(orientation.at<float>(std::lround(y0), std::lround(x0))) * sign;
  double py = std::sin(orientation.at<float>(std::lround(y0), std::lround(x0))) * sign;
  int lx = -1, ly = -1;
  for (int guard = 0; guard < 4 * len && static_cast<int>(path.strands.size()) < len; ++guard) {
    const int ix = static_cast<int>(std::lround(x)), iy = static_cast<int>(std::lround(y));
    if (ix < 0 || iy < 0 || ix >= ids.cols || iy >= ids.rows) break;
    const float a = orientation.at<float>(iy, ix);
    const uint32_t id = static_cast<uint32_t>(ids.at<int32_t>(iy, ix));
    if (!std::isfinite(a) || id == kNoStrand) break;
    if (ix != lx || iy != ly) {
      path.strands.push_back(id);
      lx = ix;
      ly = iy;
    }
    double dx = std::cos(a), dy = std::sin(a);
    if (dx * px + dy * py < 0) {
      dx = -dx;
      dy = -dy;
    }
    px = dx;
    py = dy;
    x += 0.7 * dx;
    y += 0.7 * dy;
  }
  return path;
}

// What every truth-reading subcommand starts from: the capture's layout and
// its true strands (with their wisp ids).
struct CaptureTruth {
  CaptureInfo info;
  TruthStrands truth;
};

CaptureTruth ReadCaptureTruth(const std::filesystem::path& dir) {
  return {ReadCaptureInfo(dir), ReadTruthStrands(dir / "truth")};
}

// The pixel of `image` nearest to `p`, clamped into the image.
cv::Point NearestPixel(const cv::Mat& image, const Eigen::Vector2f& p) {
  return {std::clamp(static_cast<int>(std::lround(p.x())), 0, image.cols - 1),
          std::clamp(static_cast<int>(std::lround(p.y())), 0, image.rows - 1)};
}

// The depth (mm) of the foreground in the colour frame, as the mask sees it
// with its default options.
cv::Mat ColorFrameDepth(const Sensor& sensor, const SensorFrames& frames) {
  cv::Mat cdepth;
  DepthForegroundInColor(sensor, frames.depth_mm, MaskOptions(), &cdepth);
  return cdepth;
}

uint32_t MajorityStrand(const std::vector<uint32_t>& s, size_t b, size_t e) {
  std::map<uint32_t, int> votes;
  for (size_t i = b; i < e; ++i) ++votes[s[i]];
  uint32_t best = kNoStrand;
  int n = 0;
  for (const auto& [id, v] : votes)
    if (v > n) {
      best = id;
      n = v;
    }
  return best;
}

double MedianRun(const cv::Mat& ids, const std::vector<int32_t>& wisp, bool rows) {
  std::vector<int> runs;
  const int outer = rows ? ids.rows : ids.cols, inner = rows ? ids.cols : ids.rows;
  for (int o = 0; o < outer; ++o) {
    int run = 0, last = -2;
    for (int i = 0; i <= inner; ++i) {
      int w = -1;
      if (i < inner) {
        const uint32_t id =
            static_cast<uint32_t>(rows ? ids.at<int32_t>(o, i) : ids.at<int32_t>(i, o));
        if (id != kNoStrand && id < wisp.size()) w = wisp[id];
      }
      if (w == last && w >= 0) {
        ++run;
      } else {
        if (last >= 0 && run > 0) runs.push_back(run);
        run = w >= 0 ? 1 : 0;
        last = w;
      }
    }
  }
  if (runs.empty()) return 0;
  std::nth_element(runs.begin(), runs.begin() + runs.size() / 2, runs.end());
  return runs[runs.size() / 2];
}

// crop IN OUT.png X Y W H [--scale S]: a PNG crop of an image (for looking
// at a capture's color.jpg beside the paper's figures).
void Crop(const std::string& in_path, const std::string& out_path, const cv::Rect& r,
          double scale) {
  const cv::Mat in = cv::imread(in_path, cv::IMREAD_COLOR);
  HAIRLAB_CHECK(!in.empty(), "cannot read ", in_path);
  const cv::Rect box = r & cv::Rect(0, 0, in.cols, in.rows);
  HAIRLAB_CHECK(!box.empty(), "crop: the box ", r.x, " ", r.y, " ", r.width, " ", r.height,
                " lies outside the ", in.cols, "x", in.rows, " image ", in_path);
  cv::Mat out = in(box).clone();
  if (scale != 1.0) cv::resize(out, out, cv::Size(), scale, scale, cv::INTER_AREA);
  HAIRLAB_CHECK(cv::imwrite(out_path, out), "cannot write ", out_path);
}

// Pixels of a polyline (rounded, consecutive duplicates dropped; dense enough
// for skeleton polylines, whose points are neighbouring pixels).
std::vector<uint32_t> PolylineStrands(const std::vector<Eigen::Vector2f>& line, const cv::Mat& ids) {
  std::vector<uint32_t> out;
  for (size_t i = 0; i < line.size(); ++i) {
    const Eigen::Vector2f a = i ? line[i - 1] : line[i], b = line[i];
    const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm())));
    for (int k = i ? 1 : 0; k <= steps; ++k) {
      const Eigen::Vector2f p = a + (b - a) * (static_cast<float>(k) / steps);
      const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
      if (x < 0 || y < 0 || x >= ids.cols || y >= ids.rows) continue;
      const uint32_t id = static_cast<uint32_t>(ids.at<int32_t>(y, x));
      if (id != kNoStrand) out.push_back(id);
    }
  }
  return out;
}

// joins CAPTURE RECON: each 2D connection of RECON/<sensor>/strands2d.json
// scored as eval does, with its segments' wisp purity, its gap and its turn,
// so one sees what wrong joins look like.
void Joins(const std::filesystem::path& dir, const std::filesystem::path& recon) {
  const auto [info, truth] = ReadCaptureTruth(dir);
  const std::vector<int32_t>& wisp = truth.wisp_id;
  for (const Sensor& sensor : info.sensors) {
    const TruthSensorImages t = ReadTruthSensor(dir / "truth", sensor);
    const Strands2D s2 = ReadStrands2D(recon / sensor.name / "strands2d.json");
    const cv::Mat cdepth = ColorFrameDepth(sensor, ReadSensorFrames(dir, sensor));
    // Median depth (mm) of the first (head) or last 10 points of a polyline.
    auto end_depth = [&](const std::vector<Eigen::Vector2f>& l, bool last) {
      std::vector<float> v;
      const int n = static_cast<int>(l.size());
      for (int k = 0; k < std::min(n, 10); ++k) {
        const Eigen::Vector2f& p = l[last ? n - 1 - k : k];
        const auto [x, y] = NearestPixel(cdepth, p);
        if (cdepth.at<float>(y, x) > 0) v.push_back(cdepth.at<float>(y, x));
      }
      if (v.empty()) return -1.f;
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      return 1000 * v[v.size() / 2];
    };
    struct Info {
      int32_t wisp = -1;
      double purity = 0;
      const Segment2D* seg = nullptr;
    };
    std::map<int, Info> seg;
    for (const Segment2D& sg : s2.segments) {
      const std::vector<uint32_t> st = PolylineStrands(sg.polyline, t.strand_id);
      Info in;
      in.seg = &sg;
      if (!st.empty()) {
        const uint32_t m = MajorityStrand(st, 0, st.size());
        in.wisp = m < wisp.size() ? wisp[m] : -1;
        int same = 0;
        for (uint32_t id : st) same += id < wisp.size() && wisp[id] == in.wisp;
        in.purity = static_cast<double>(same) / st.size();
      }
      seg[sg.id] = in;
    }
    // Bins: min purity of the two segments; turn angle of the join.
    int n = 0, ok = 0;
    std::map<int, std::pair<int, int>> by_purity, by_turn, by_lateral, by_length, by_y, by_depth;
    auto length = [](const Segment2D& sg) {
      double l = 0;
      for (size_t i = 1; i < sg.polyline.size(); ++i) l += (sg.polyline[i] - sg.polyline[i - 1]).norm();
      return l;
    };
    for (const Strand2D& st : s2.strands)
      for (size_t k = 1; k < st.segment_ids.size(); ++k) {
        const Info& a = seg[st.segment_ids[k - 1]];
        const Info& b = seg[st.segment_ids[k]];
        const bool good = a.wisp >= 0 && a.wisp == b.wisp;
        ++n;
        ok += good;
        const double pmin = std::min(a.purity, b.purity);
        auto& bp = by_purity[std::min(4, static_cast<int>(pmin * 5))];
        ++bp.first;
        bp.second += good;
        // Segments run head to tail within the strand: a's tail joins b's head.
        const auto& ca = a.seg->control_points;
        const auto& cb = b.seg->control_points;
        const Eigen::Vector2f da = (ca[9] - ca[7]).normalized(), db = (cb[2] - cb[0]).normalized();
        const double turn =
            std::acos(std::clamp(static_cast<double>(da.dot(db)), -1.0, 1.0)) * 180 / std::numbers::pi;
        auto& bt = by_turn[std::min(4, static_cast<int>(turn / 5))];
        ++bt.first;
        bt.second += good;
        const Eigen::Vector2f gap = cb[0] - ca[9];
        const double lateral = std::abs(gap.x() * da.y() - gap.y() * da.x());
        auto& bl = by_lateral[std::min(4, static_cast<int>(lateral))];
        ++bl.first;
        bl.second += good;
        auto& bn = by_length[std::min(5, static_cast<int>(std::min(length(*a.seg), length(*b.seg)) / 20))];
        ++bn.first;
        bn.second += good;
        const float za = end_depth(a.seg->polyline, true), zb = end_depth(b.seg->polyline, false);
        auto& bz = by_depth[za < 0 || zb < 0 ? -1 : std::min(5, static_cast<int>(std::abs(za - zb) / 3))];
        ++bz.first;
        bz.second += good;
        auto& by = by_y[static_cast<int>(ca[9].y() / 108)];
        ++by.first;
        by.second += good;
      }
    std::printf("%s: %d connections, %d correct (%.3f)\n", sensor.name.c_str(), n, ok,
                n ? static_cast<double>(ok) / n : 0.0);
    auto show = [](const char* what, const std::map<int, std::pair<int, int>>& m, double w) {
      std::printf("  %s:", what);
      for (const auto& [b, c] : m)
        std::printf("  [%g,%g) %d/%d", b * w, (b + 1) * w, c.second, c.first);
      std::printf("\n");
    };
    show("min segment purity", by_purity, 0.2);
    show("turn deg", by_turn, 5);
    show("lateral px", by_lateral, 1);
    show("min segment length px", by_length, 20);
    show("join y px", by_y, 108);
    show("depth step mm", by_depth, 3);
  }
}

// maskdiff TRUTH_MASK RECON_MASK COLOR OUT.png: false positives (blue) and
// misses (red) of a computed hair mask over the color image.
void MaskDiff(const std::string& truth_path, const std::string& recon_path,
              const std::string& color_path, const std::string& out_path) {
  const cv::Mat t8 = cv::imread(truth_path, cv::IMREAD_GRAYSCALE);
  const cv::Mat r8 = cv::imread(recon_path, cv::IMREAD_GRAYSCALE);
  cv::Mat c = cv::imread(color_path, cv::IMREAD_COLOR);
  HAIRLAB_CHECK(!t8.empty(), "cannot read ", truth_path);
  HAIRLAB_CHECK(!r8.empty(), "cannot read ", recon_path);
  HAIRLAB_CHECK(!c.empty(), "cannot read ", color_path);
  HAIRLAB_CHECK(t8.size() == r8.size() && t8.size() == c.size(),
                "maskdiff: the two masks and the color image differ in size");
  const cv::Mat t = t8 > 127, r = r8 > 127;
  const int inter = cv::countNonZero(t & r), fp = cv::countNonZero(r & ~t),
            fn = cv::countNonZero(t & ~r);
  std::printf("truth %d recon %d inter %d fp %d fn %d iou %.4f\n", cv::countNonZero(t),
              cv::countNonZero(r), inter, fp, fn, double(inter) / (inter + fp + fn));
  c.setTo(cv::Scalar(255, 0, 0), r & ~t);
  c.setTo(cv::Scalar(0, 0, 255), t & ~r);
  HAIRLAB_CHECK(cv::imwrite(out_path, c), "cannot write ", out_path);
}

// The mask options of the mask modes: the computed mask, with `sets` (k=v,
// MaskOptions keys) applied.
MaskOptions ComputedMaskOptions(const std::vector<std::string>& sets) {
  MaskOptions o;
  o.use_capture_mask = false;
  for (const std::string& kv : sets) SetOption(&o, kv);
  return o;
}

// maskeval OUTDIR CAPTURE... [--set k=v]...: the computed hair
// mask (use_capture_mask off; k=v are MaskOptions keys) of every sensor of
// every capture against the truth mask: IoU, false positives, misses, time,
// the errors by distance to the mask's outline (rim or gap), what the depth
// foreground alone covers; writes OUTDIR/<capture>_<sensor>_{diff,mask,fg,
// cdepth}.png (diff, fg: blue false, red missed; cdepth: 0.65-0.95 m).
void MaskEval(const std::filesystem::path& out, const std::vector<std::string>& captures,
              const std::vector<std::string>& sets) {
  const MaskOptions o = ComputedMaskOptions(sets);
  std::filesystem::create_directories(out);
  double sum_iou = 0;
  int n = 0;
  for (const std::filesystem::path dir : captures) {
    const CaptureInfo info = ReadCaptureInfo(dir);
    for (const Sensor& sensor : info.sensors) {
      const TruthSensorImages t = ReadTruthSensor(dir / "truth", sensor);
      const SensorFrames frames = ReadSensorFrames(dir, sensor);
      MaskSummary sum;
      const cv::Mat r = ComputeHairMask(sensor, frames, o, &sum);
      const cv::Mat tm = t.hair_mask > 127;
      const int inter = cv::countNonZero(tm & r), fp = cv::countNonZero(r & ~tm),
                fn = cv::countNonZero(tm & ~r);
      const double iou = double(inter) / std::max(1, inter + fp + fn);
      sum_iou += iou;
      ++n;
      std::printf("%-12s %-6s iou %.4f truth %7d fp %6d fn %6d  %.0f ms (refine %.0f ms)\n",
                  dir.filename().string().c_str(), sensor.name.c_str(), iou, cv::countNonZero(tm),
                  fp, fn, sum.seconds * 1e3, sum.refine_s * 1e3);
      // Errors by distance (px) to the computed mask's outline: a rim or a gap.
      {
        cv::Mat din, dout;
        cv::distanceTransform(r, din, cv::DIST_L2, 3);
        cv::distanceTransform(~r, dout, cv::DIST_L2, 3);
        const float edges[] = {0, 2.5f, 5.5f, 10.5f, 20.5f, 1e9f};
        std::printf("%-12s %-6s   by distance to outline (<=2,<=5,<=10,<=20,>20): fp", "", "");
        for (int pass = 0; pass < 2; ++pass) {
          const cv::Mat& d = pass == 0 ? din : dout;
          const cv::Mat err = pass == 0 ? (r & ~tm) : (tm & ~r);
          if (pass == 1) std::printf("  fn");
          for (int b = 0; b < 5; ++b)
            std::printf(" %d", cv::countNonZero(err & (d > edges[b]) & (d <= edges[b + 1])));
        }
        std::printf("\n");
      }
      cv::Mat c = frames.color.clone();
      c.setTo(cv::Scalar(255, 0, 0), r & ~tm);
      c.setTo(cv::Scalar(0, 0, 255), tm & ~r);
      const std::string stem = dir.filename().string() + "_" + sensor.name;
      const std::string diff_path = (out / (stem + "_diff.png")).string();
      HAIRLAB_CHECK(cv::imwrite(diff_path, c), "cannot write ", diff_path);
      const std::string mask_path = (out / (stem + "_mask.png")).string();
      HAIRLAB_CHECK(cv::imwrite(mask_path, r), "cannot write ", mask_path);
      // The depth foreground alone, against the truth (how much of the truth it covers).
      cv::Mat cdepth;
      const cv::Mat fg = DepthForegroundInColor(sensor, frames.depth_mm, o, &cdepth);
      std::printf("%-12s %-6s   depth foreground %7d, truth outside it %6d; no layer depth:"
                  " fp %d tp %d\n",
                  "", "", cv::countNonZero(fg), cv::countNonZero(tm & ~fg),
                  cv::countNonZero(r & ~tm & (cdepth == 0)),
                  cv::countNonZero(r & tm & (cdepth == 0)));
      cv::Mat f = frames.color.clone();
      f.setTo(cv::Scalar(255, 0, 0), fg & ~tm);
      f.setTo(cv::Scalar(0, 0, 255), tm & ~fg);
      const std::string fg_path = (out / (stem + "_fg.png")).string();
      HAIRLAB_CHECK(cv::imwrite(fg_path, f), "cannot write ", fg_path);
      cv::Mat d8;
      cdepth.convertTo(d8, CV_8U, 255.0 / 0.3, -255.0 / 0.3 * 0.65);  // 0.65-0.95 m
      const std::string cdepth_path = (out / (stem + "_cdepth.png")).string();
      HAIRLAB_CHECK(cv::imwrite(cdepth_path, d8), "cannot write ", cdepth_path);
    }
  }
  std::printf("mean iou %.4f over %d views\n", n ? sum_iou / n : 0.0, n);
}

// maskcues CAPTURE... [--set k=v]...: for the computed hair mask's true (tp)
// and false (fp) pixels, how they split by two cues that could carve skin,
// scalp or wall seen through wisp gaps: the
// registered range-corrected IR relative to its median over the mask, and
// the registered depth behind the local nearest mask depth (min over 31 px).
// Writes <capture>_<sensor>_ir.png (IR / median x 50) in the working directory.
void MaskCues(const std::vector<std::string>& captures, const std::vector<std::string>& sets) {
  const MaskOptions o = ComputedMaskOptions(sets);
  for (const std::filesystem::path dir : captures) {
    const CaptureInfo info = ReadCaptureInfo(dir);
    for (const Sensor& sensor : info.sensors) {
      const TruthSensorImages t = ReadTruthSensor(dir / "truth", sensor);
      const SensorFrames frames = ReadSensorFrames(dir, sensor);
      const cv::Mat r = ComputeHairMask(sensor, frames, o);
      const cv::Mat tm = t.hair_mask > 127;
      cv::Mat cdepth, cir;
      DepthForegroundInColor(sensor, frames.depth_mm, o, &cdepth, frames.ir, &cir);
      std::vector<float> v;
      for (int y = 0; y < r.rows; ++y)
        for (int x = 0; x < r.cols; ++x)
          if (r.at<uchar>(y, x) && cir.at<float>(y, x) > 0) v.push_back(cir.at<float>(y, x));
      float med = 1;
      if (!v.empty()) {
        std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
        med = v[v.size() / 2];
      }
      cv::Mat zd = cdepth.clone();
      zd.setTo(100.f, (cdepth <= 0) | (r == 0));
      cv::Mat zmin;
      cv::erode(zd, zmin, cv::getStructuringElement(cv::MORPH_RECT, {31, 31}));
      {  // IR / median x 50 (ratio 5 = white), for looking at.
        cv::Mat ir8;
        cir.convertTo(ir8, CV_8U, 50.0 / med);
        const std::string ir_path = dir.filename().string() + "_" + sensor.name + "_ir.png";
        HAIRLAB_CHECK(cv::imwrite(ir_path, ir8), "cannot write ", ir_path);
      }
      const float ir_edges[] = {0.5f, 0.8f, 1.25f, 1.6f, 2.f, 3.f};
      const float dz_edges[] = {0.01f, 0.02f, 0.03f, 0.05f, 0.08f};
      std::printf("%-12s %-6s median ir %.0f\n", dir.filename().string().c_str(),
                  sensor.name.c_str(), med);
      for (int pass = 0; pass < 2; ++pass) {
        const cv::Mat sel = pass == 0 ? (r & tm) : (r & ~tm);
        int noir = 0, irb[7] = {0}, dzb[6] = {0};
        for (int y = 0; y < r.rows; ++y)
          for (int x = 0; x < r.cols; ++x) {
            if (!sel.at<uchar>(y, x)) continue;
            const float a = cir.at<float>(y, x);
            if (a <= 0) {
              ++noir;
              continue;
            }
            int b = 0;
            while (b < 6 && a / med > ir_edges[b]) ++b;
            ++irb[b];
            const float dz = cdepth.at<float>(y, x) - zmin.at<float>(y, x);
            int c = 0;
            while (c < 5 && dz > dz_edges[c]) ++c;
            ++dzb[c];
          }
        std::printf("  %s none %d  ir/med <.5 .8 1.25 1.6 2 3 >3:", pass ? "fp" : "tp", noir);
        for (int b : irb) std::printf(" %d", b);
        std::printf("  behind cm <1 2 3 5 8 >8:");
        for (int c : dzb) std::printf(" %d", c);
        std::printf("\n");
      }
    }
  }
}

// segcues CAPTURE RECON: per segment of RECON/<sensor>/strands2d.json,
// its wisp purity beside image cues that could tell a straddling segment: the
// largest along-line colour jump (mean colour of 8 px before against 8 px
// after a point) and the mean colour difference between the two sides of the
// line (3 px off it), binned by purity.
void SegCues(const std::filesystem::path& dir, const std::filesystem::path& recon) {
  const auto [info, truth] = ReadCaptureTruth(dir);
  const std::vector<int32_t>& wisp = truth.wisp_id;
  for (const Sensor& sensor : info.sensors) {
    const TruthSensorImages t = ReadTruthSensor(dir / "truth", sensor);
    const Strands2D s2 = ReadStrands2D(recon / sensor.name / "strands2d.json");
    cv::Mat color = cv::imread((dir / sensor.name / "color.jpg").string(), cv::IMREAD_COLOR), cf;
    color.convertTo(cf, CV_32FC3);
    const SensorFrames frames = ReadSensorFrames(dir, sensor);
    const cv::Mat conf = ReadExr(recon / sensor.name / "confidence.exr");
    const cv::Mat field = ReadExr(recon / sensor.name / "orientation.exr");
    const cv::Mat cdepth = ColorFrameDepth(sensor, frames);
    auto dat = [&](Eigen::Vector2f p) {
      const auto [x, y] = NearestPixel(cf, p);
      return cdepth.at<float>(y, x);
    };
    cv::GaussianBlur(cf, cf, cv::Size(), 1.0);
    auto at = [&](Eigen::Vector2f p) {
      const auto [x, y] = NearestPixel(cf, p);
      return cf.at<cv::Vec3f>(y, x);
    };
    // bins by purity: count, sum jump, sum side
    const int kB = 5;
    std::vector<std::vector<double>> jumps(kB), sides(kB), djumps(kB), confs(kB), devs(kB), bright(kB);
    for (const Segment2D& sg : s2.segments) {
      const auto& l = sg.polyline;
      const int n = static_cast<int>(l.size());
      if (n < 20) continue;
      const std::vector<uint32_t> st = PolylineStrands(l, t.strand_id);
      if (st.empty()) continue;
      const uint32_t m = MajorityStrand(st, 0, st.size());
      const int32_t w = m < wisp.size() ? wisp[m] : -1;
      int same = 0;
      for (uint32_t id : st) same += id < wisp.size() && wisp[id] == w;
      const double purity = static_cast<double>(same) / st.size();
      std::vector<cv::Vec3f> c(n);
      for (int i = 0; i < n; ++i) c[i] = at(l[i]);
      double best = 0;
      const int W = 8;
      for (int i = W; i + W < n; ++i) {
        cv::Vec3f a(0, 0, 0), b(0, 0, 0);
        for (int k = 1; k <= W; ++k) a += c[i - k], b += c[i + k];
        best = std::max(best, cv::norm(a - b) / W);
      }
      double dbest = 0;
      const int WD = 10;
      for (int i = WD; i + WD < n; ++i) {
        std::vector<float> a, b;
        for (int k = 1; k <= WD; ++k) {
          if (dat(l[i - k]) > 0) a.push_back(dat(l[i - k]));
          if (dat(l[i + k]) > 0) b.push_back(dat(l[i + k]));
        }
        if (a.size() < 4 || b.size() < 4) continue;
        std::nth_element(a.begin(), a.begin() + a.size() / 2, a.end());
        std::nth_element(b.begin(), b.begin() + b.size() / 2, b.end());
        dbest = std::max(dbest, 1000.0 * std::abs(a[a.size() / 2] - b[b.size() / 2]));
      }
      double cs = 0, dv = 0, br = 0;
      int nc = 0, nd = 0;
      for (int i = 0; i < n; ++i) {
        const auto [x, y] = NearestPixel(cf, l[i]);
        cs += conf.at<float>(y, x);
        const cv::Vec3f cc = cf.at<cv::Vec3f>(y, x);
        br += (cc[0] + cc[1] + cc[2]) / 3;
        ++nc;
        if (i >= 3 && i + 3 < n && std::isfinite(field.at<float>(y, x))) {
          const Eigen::Vector2f d = (l[i + 3] - l[i - 3]).normalized();
          const float th = field.at<float>(y, x);
          dv += std::acos(std::min(1.f, std::abs(d.x() * std::cos(th) + d.y() * std::sin(th)))) * 180 / M_PI;
          ++nd;
        }
      }
      double side = 0;
      int ns = 0;
      for (int i = 2; i + 2 < n; ++i) {
        Eigen::Vector2f d = (l[i + 2] - l[i - 2]).normalized(), nn(-d.y(), d.x());
        side += cv::norm(at(l[i] + 3 * nn) - at(l[i] - 3 * nn));
        ++ns;
      }
      const int b = std::min(kB - 1, static_cast<int>(purity * kB));
      jumps[b].push_back(best);
      sides[b].push_back(ns ? side / ns : 0);
      djumps[b].push_back(dbest);
      confs[b].push_back(nc ? cs / nc : 0);
      devs[b].push_back(nd ? dv / nd : 0);
      bright[b].push_back(nc ? br / nc : 0);
    }
    std::printf("%s\n", sensor.name.c_str());
    for (int b = 0; b < kB; ++b) {
      auto q = [](std::vector<double> v, double f) {
        if (v.empty()) return 0.0;
        std::sort(v.begin(), v.end());
        return v[static_cast<size_t>(f * (v.size() - 1))];
      };
      std::printf("  purity [%.1f,%.1f) n=%3zu jump q25/50/75 %5.1f %5.1f %5.1f  side %5.1f %5.1f %5.1f  depth mm %5.1f %5.1f %5.1f\n",
                  b / 5.0, (b + 1) / 5.0, jumps[b].size(), q(jumps[b], .25), q(jumps[b], .5),
                  q(jumps[b], .75), q(sides[b], .25), q(sides[b], .5), q(sides[b], .75), q(djumps[b], .25),
                  q(djumps[b], .5), q(djumps[b], .75));
      std::printf("        conf %.3f %.3f %.3f  field dev %4.1f %4.1f %4.1f  bright %5.1f %5.1f %5.1f\n",
                  q(confs[b], .25), q(confs[b], .5), q(confs[b], .75), q(devs[b], .25),
                  q(devs[b], .5), q(devs[b], .75), q(bright[b], .25), q(bright[b], .5),
                  q(bright[b], .75));
    }
  }
}

// showseg CAPTURE RECON SENSOR OUTPREFIX [--max-purity 0.6] [--count 4]:
// crops (colour with the segment in red | true wisp map) of impure segments.
void ShowSeg(const std::filesystem::path& dir, const std::filesystem::path& recon,
             const std::string& name, const std::string& prefix, double maxp, int count) {
  const auto [info, truth] = ReadCaptureTruth(dir);
  const std::vector<int32_t>& wisp = truth.wisp_id;
  for (const Sensor& sensor : info.sensors) {
    if (sensor.name != name) continue;
    const TruthSensorImages t = ReadTruthSensor(dir / "truth", sensor);
    const Strands2D s2 = ReadStrands2D(recon / sensor.name / "strands2d.json");
    cv::Mat color = cv::imread((dir / sensor.name / "color.jpg").string(), cv::IMREAD_COLOR);
    cv::Mat wm(color.size(), CV_8UC3, cv::Scalar(0, 0, 0));
    for (int y = 0; y < wm.rows; ++y)
      for (int x = 0; x < wm.cols; ++x) {
        const uint32_t id = static_cast<uint32_t>(t.strand_id.at<int32_t>(y, x));
        if (id == kNoStrand || id >= wisp.size()) continue;
        uint32_t h = static_cast<uint32_t>(wisp[id]) * 2654435761u;
        wm.at<cv::Vec3b>(y, x) = cv::Vec3b(64 + h % 192, 64 + (h >> 8) % 192, 64 + (h >> 16) % 192);
      }
    int shown = 0;
    for (const Segment2D& sg : s2.segments) {
      const std::vector<uint32_t> st = PolylineStrands(sg.polyline, t.strand_id);
      if (st.size() < 20) continue;
      const uint32_t m = MajorityStrand(st, 0, st.size());
      const int32_t w = m < wisp.size() ? wisp[m] : -1;
      int same = 0;
      for (uint32_t id : st) same += id < wisp.size() && wisp[id] == w;
      const double purity = static_cast<double>(same) / st.size();
      if (purity >= maxp) continue;
      std::vector<cv::Point> pts;
      for (const auto& p : sg.polyline) pts.emplace_back(std::lround(p.x()), std::lround(p.y()));
      cv::Rect r = cv::boundingRect(pts);
      r.x -= 15, r.y -= 15, r.width += 30, r.height += 30;
      r &= cv::Rect(0, 0, color.cols, color.rows);
      cv::Mat a = color(r).clone(), b = wm(r).clone(), a2 = a.clone();
      for (const auto& p : pts) {
        const cv::Point q = p - r.tl();
        if (q.inside(cv::Rect(0, 0, a.cols, a.rows))) {
          a.at<cv::Vec3b>(q) = cv::Vec3b(0, 0, 255);
          b.at<cv::Vec3b>(q) = cv::Vec3b(255, 255, 255);
        }
      }
      cv::Mat out;
      cv::hconcat(std::vector<cv::Mat>{a2, a, b}, out);
      cv::resize(out, out, cv::Size(), 3, 3, cv::INTER_NEAREST);
      std::printf("segment %d purity %.2f box %d %d %d %d\n", sg.id, purity, r.x, r.y, r.width, r.height);
      cv::imwrite(prefix + std::to_string(shown) + ".png", out);
      if (++shown >= count) break;
    }
  }
}

// joinclass CAPTURE RECON [OUT.csv]: the 2D connections scored exactly as
// eval scores them (eval/metrics2d.cc: a segment's wisp is the wisp of its
// most frequent true strand), the wrong ones put in classes:
//   c: a joined segment has no strand id (off the hair);
//   d: an evaluation artefact: both segments' most frequent *wisp* (pixel
//      vote) is the same, only their most frequent strand's wisp differs;
//   a: a joined segment is mixed (< 80 % of its pixels in one wisp);
//   b: both pure (>= 80 %) but of different wisps: a jump across a ribbon
//      boundary, with its gap (end to end, px) and lateral offset (the other
//      end's distance from the grown end's line, px).
// For class a, where the wisp changes along the mixed segment (the best single
// change point), as arc length from the joined end. OUT.csv: one row per join.
struct JoinSeg {
  int32_t eval_wisp = -1;  // wisp of the most frequent strand
  int32_t vote_wisp = -1;  // most frequent wisp
  double purity = 0;       // share of pixels in vote_wisp
  double length = 0;
  double change_from_head = -1;  // arc length of the wisp change point, -1 none
  double max_dev = 0, median_dev = 0;
  const Segment2D* seg = nullptr;
};

JoinSeg ClassifySegment(const Segment2D& sg, const cv::Mat& ids, const std::vector<int32_t>& wisp,
                        const cv::Mat& field) {
  JoinSeg out;
  out.seg = &sg;
  const auto& l = sg.polyline;
  for (size_t i = 1; i < l.size(); ++i) out.length += (l[i] - l[i - 1]).norm();
  const std::vector<cv::Point> px = RasterizePolyline(l, ids.cols, ids.rows);
  std::map<uint32_t, int> sv;
  std::map<int32_t, int> wv;
  std::vector<int32_t> seq;  // wisp per pixel (-1 none), in order
  for (const cv::Point& p : px) {
    const uint32_t id = static_cast<uint32_t>(ids.at<int32_t>(p.y, p.x));
    if (id == kNoStrand) continue;
    ++sv[id];
    const int32_t w = id < wisp.size() ? wisp[id] : -1;
    ++wv[w];
    seq.push_back(w);
  }
  int best = 0;
  for (const auto& [id, n] : sv)
    if (n > best) {
      best = n;
      out.eval_wisp = id < wisp.size() ? wisp[id] : -1;
    }
  best = 0;
  for (const auto& [w, n] : wv)
    if (n > best) {
      best = n;
      out.vote_wisp = w;
    }
  if (!seq.empty()) out.purity = static_cast<double>(best) / seq.size();
  // Best single change point: prefix majority + suffix majority.
  if (out.purity < 0.8 && seq.size() >= 4) {
    int best_score = -1, best_k = -1;
    for (size_t k = 2; k + 2 <= seq.size(); ++k) {
      std::map<int32_t, int> a, b;
      for (size_t i = 0; i < k; ++i) ++a[seq[i]];
      for (size_t i = k; i < seq.size(); ++i) ++b[seq[i]];
      int ma = 0, mb = 0;
      for (auto& [w, n] : a) ma = std::max(ma, n);
      for (auto& [w, n] : b) mb = std::max(mb, n);
      if (ma + mb > best_score) {
        best_score = ma + mb;
        best_k = static_cast<int>(k);
      }
    }
    out.change_from_head = out.length * best_k / seq.size();
  }
  // Field deviation along the line (6 px chords, as the trace field test).
  std::vector<double> dev;
  const int n = static_cast<int>(l.size());
  for (int i = 3; i + 3 < n; ++i) {
    const Eigen::Vector2f t = l[i + 3] - l[i - 3];
    const int x = std::lround(l[i].x()), y = std::lround(l[i].y());
    if (x < 0 || y < 0 || x >= field.cols || y >= field.rows || t.norm() == 0) continue;
    const float th = field.at<float>(y, x);
    if (!std::isfinite(th)) continue;
    dev.push_back(OrientationDifferenceDeg(std::atan2(t.y(), t.x()), th));
  }
  if (!dev.empty()) {
    std::vector<double> d = dev;
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    out.median_dev = d[d.size() / 2];
    // Sustained maximum: the largest 5-point running mean.
    for (size_t i = 0; i + 5 <= dev.size(); ++i) {
      double s = 0;
      for (size_t k = 0; k < 5; ++k) s += dev[i + k];
      out.max_dev = std::max(out.max_dev, s / 5);
    }
  }
  return out;
}

void JoinClass(const std::filesystem::path& dir, const std::filesystem::path& recon,
               const std::string& csv_path) {
  FILE* csv = csv_path.empty() ? nullptr : std::fopen(csv_path.c_str(), "w");
  HAIRLAB_CHECK(csv_path.empty() || csv != nullptr, "cannot write ", csv_path);
  if (csv)
    std::fprintf(csv,
                 "sensor,a,b,good,cls,pa,pb,la,lb,gap,lateral,turn,ca,cb,devmaxa,devmaxb,"
                 "devmeda,devmedb,fa,fb,fgap\n");
  const auto [info, truth] = ReadCaptureTruth(dir);
  const std::vector<int32_t>& wisp = truth.wisp_id;
  for (const Sensor& sensor : info.sensors) {
    const TruthSensorImages t = ReadTruthSensor(dir / "truth", sensor);
    const Strands2D s2 = ReadStrands2D(recon / sensor.name / "strands2d.json");
    const cv::Mat field = ReadExr(recon / sensor.name / "orientation.exr");
    std::map<int, JoinSeg> segs;
    for (const Segment2D& sg : s2.segments) segs[sg.id] = ClassifySegment(sg, t.strand_id, wisp, field);
    int n = 0, ok = 0;
    std::map<char, int> cls;
    std::vector<std::pair<double, double>> b_gap_lat;
    std::vector<double> a_change;
    for (const Strand2D& st : s2.strands)
      for (size_t k = 1; k < st.segment_ids.size(); ++k) {
        const JoinSeg& a = segs[st.segment_ids[k - 1]];
        const JoinSeg& b = segs[st.segment_ids[k]];
        const bool good = a.eval_wisp >= 0 && a.eval_wisp == b.eval_wisp;
        ++n;
        ok += good;
        const auto& ca = a.seg->control_points;
        const auto& cb = b.seg->control_points;
        const Eigen::Vector2f da = (ca[9] - ca[7]).normalized(), db = (cb[2] - cb[0]).normalized();
        const double turn = std::acos(std::clamp(static_cast<double>(da.dot(db)), -1.0, 1.0)) *
                            180 / std::numbers::pi;
        const Eigen::Vector2f g = cb[0] - ca[9];
        const double gap = g.norm();
        const double lateral = std::max(std::abs(g.x() * da.y() - g.y() * da.x()),
                                        std::abs(g.x() * db.y() - g.y() * db.x()));
        char c = '+';
        if (!good) {
          if (a.eval_wisp < 0 || b.eval_wisp < 0)
            c = 'c';
          else if (a.vote_wisp == b.vote_wisp)
            c = 'd';
          else if (a.purity < 0.8 || b.purity < 0.8)
            c = 'a';
          else
            c = 'b';
          ++cls[c];
          if (c == 'b') b_gap_lat.push_back({gap, lateral});
          if (c == 'a') {
            // a's joined end is its tail, b's its head.
            if (a.purity < 0.8) a_change.push_back(a.length - a.change_from_head);
            if (b.purity < 0.8) a_change.push_back(b.change_from_head);
          }
        }
        // Field agreement at the join: each end's tangent and the gap.
        auto field_dev = [&](Eigen::Vector2f p, Eigen::Vector2f d) {
          const auto [x, y] = NearestPixel(field, p);
          const float th = field.at<float>(y, x);
          if (!std::isfinite(th) || d.norm() < 1e-6) return -1.0;
          return OrientationDifferenceDeg(std::atan2(d.y(), d.x()), th);
        };
        const double fa = field_dev(ca[9], da), fb = field_dev(cb[0], db);
        const double fgap = gap < 2 ? -1 : field_dev(0.5f * (ca[9] + cb[0]), g);
        if (csv)
          std::fprintf(csv, "%s,%d,%d,%d,%c,%.3f,%.3f,%.1f,%.1f,%.2f,%.2f,%.1f,%.1f,%.1f,%.1f,%.1f,%.1f,%.1f,%.1f,%.1f,%.1f\n",
                       sensor.name.c_str(), a.seg->id, b.seg->id, good, c, a.purity, b.purity,
                       a.length, b.length, gap, lateral, turn,
                       a.change_from_head < 0 ? -1 : a.length - a.change_from_head,
                       b.change_from_head, a.max_dev, b.max_dev, a.median_dev, b.median_dev, fa, fb, fgap);
      }
    std::printf("%s: %d connections, %d correct (%.3f); wrong: a(mixed) %d  b(pure, different) %d  "
                "c(off hair) %d  d(eval artefact) %d\n",
                sensor.name.c_str(), n, ok, n ? static_cast<double>(ok) / n : 0.0, cls['a'],
                cls['b'], cls['c'], cls['d']);
    if (!b_gap_lat.empty()) {
      std::printf("  b gap/lateral px:");
      for (auto [gp, lt] : b_gap_lat) std::printf(" %.1f/%.1f", gp, lt);
      std::printf("\n");
    }
    if (!a_change.empty()) {
      std::sort(a_change.begin(), a_change.end());
      std::printf("  a: wisp change at px from the joined end:");
      for (double v : a_change) std::printf(" %.0f", v);
      std::printf("\n");
    }
  }
  if (csv) std::fclose(csv);
}

// cues CAPTURE OUT.csv [--set k=v]...: runs the 2D pipeline
// (Options2D, k=v its keys) on every sensor of CAPTURE and writes every
// candidate join grow2d considered (recon/grow2d.h JoinCandidate: the joined
// ones and the near misses, each end pair once, its first round) with its cues
// and its truth label as eval scores a join (both segments' most frequent
// strand in one wisp), for ranking the cues. Prints, per
// sensor, the joins and their share as eval would score them.
void Cues(const std::filesystem::path& dir, const std::string& csv_path,
          const std::vector<std::string>& sets) {
  Options2D o;
  for (const std::string& kv : sets) SetOption(&o, kv);
  FILE* csv = std::fopen(csv_path.c_str(), "w");
  HAIRLAB_CHECK(csv != nullptr, "cannot write ", csv_path);
  std::fprintf(csv,
               "sensor,round,a,b,passed,accepted,good,pa,pb,reach,gap,lateral,turn,gapfield,"
               "endfield,dstep,cstep,la,lb,fda,fdb,dja,djb,ba,bb,cfa,cfb\n");
  const auto [info, truth] = ReadCaptureTruth(dir);
  const std::vector<int32_t>& wisp = truth.wisp_id;
  for (const Sensor& sensor : info.sensors) {
    const TruthSensorImages t = ReadTruthSensor(dir / "truth", sensor);
    const SensorFrames frames = ReadSensorFrames(dir, sensor);
    std::vector<JoinCandidate> cands;
    const View2D view = RunPipeline2D({.sensor = sensor, .frames = frames, .candidates = &cands}, o);
    std::map<int, JoinSeg> segs;
    for (const Segment2D& sg : view.strands.segments)
      segs[sg.id] = ClassifySegment(sg, t.strand_id, wisp, view.orientation);
    std::map<std::pair<int, int>, JoinCandidate> uniq;
    for (const JoinCandidate& c : cands) {
      const int ea = 2 * c.segment_a + c.a_at_tail, eb = 2 * c.segment_b + c.b_at_tail;
      auto [it, fresh] = uniq.emplace(std::make_pair(std::min(ea, eb), std::max(ea, eb)), c);
      if (!fresh) {
        it->second.passed = it->second.passed || c.passed;
        it->second.accepted = it->second.accepted || c.accepted;
      }
    }
    int acc = 0, acc_good = 0;
    for (const auto& [k, c] : uniq) {
      const JoinSeg& a = segs[c.segment_a];
      const JoinSeg& b = segs[c.segment_b];
      const bool good = a.eval_wisp >= 0 && a.eval_wisp == b.eval_wisp;
      acc += c.accepted;
      acc_good += c.accepted && good;
      std::fprintf(csv,
                   "%s,%d,%d,%d,%d,%d,%d,%.3f,%.3f,%.2f,%.2f,%.2f,%.1f,%.1f,%.1f,%.2f,%.1f,%.1f,"
                   "%.1f,%.1f,%.1f,%.2f,%.2f,%.1f,%.1f,%.3f,%.3f\n",
                   sensor.name.c_str(), c.round, c.segment_a, c.segment_b, c.passed, c.accepted,
                   good, a.purity, b.purity, c.reach_px, c.gap_px, c.lateral_px, c.turn_deg,
                   c.gap_field_deg, c.end_field_deg, c.depth_step_mm, c.colour_step, c.length_a,
                   c.length_b, c.field_dev_a, c.field_dev_b, c.depth_jump_a, c.depth_jump_b,
                   c.bright_a, c.bright_b, c.conf_a, c.conf_b);
    }
    std::printf("%s: %zu candidates, %d joined (%d right, %.3f), grow2d %.3f s\n",
                sensor.name.c_str(), uniq.size(), acc, acc_good,
                acc ? static_cast<double>(acc_good) / acc : 0.0, view.summary.grow2d.seconds);
    // Each cue's ranking of the candidates that pass every rule: the share
    // right among the first 100 and 150 (lower cue first; unknown last).
    std::vector<std::pair<const JoinCandidate*, bool>> pool;
    for (const auto& [k, c] : uniq)
      if (c.passed)
        pool.push_back({&c, segs[c.segment_a].eval_wisp >= 0 &&
                                segs[c.segment_a].eval_wisp == segs[c.segment_b].eval_wisp});
    auto known = [](double v, double unknown) { return v < 0 ? unknown : v; };
    const std::vector<std::pair<const char*, std::function<double(const JoinCandidate&)>>> by = {
        {"reach", [](const JoinCandidate& c) { return c.reach_px; }},
        {"gap", [](const JoinCandidate& c) { return c.gap_px; }},
        {"lateral", [](const JoinCandidate& c) { return c.lateral_px; }},
        {"turn", [](const JoinCandidate& c) { return c.turn_deg; }},
        {"gap field", [&](const JoinCandidate& c) { return known(c.gap_field_deg, 0); }},
        {"end field", [&](const JoinCandidate& c) { return known(c.end_field_deg, 90); }},
        {"depth step", [&](const JoinCandidate& c) { return known(c.depth_step_mm, 1e9); }},
        {"colour step", [&](const JoinCandidate& c) { return known(c.colour_step, 1e9); }},
        {"-min length", [](const JoinCandidate& c) { return -std::min(c.length_a, c.length_b); }},
        {"max field dev",
         [](const JoinCandidate& c) { return std::max(c.field_dev_a, c.field_dev_b); }},
        {"max depth jump",
         [&](const JoinCandidate& c) {
           return std::min(c.depth_jump_a, c.depth_jump_b) < 0
                      ? 1e9
                      : std::max(c.depth_jump_a, c.depth_jump_b);
         }},
        {"-min bright", [](const JoinCandidate& c) { return -std::min(c.bright_a, c.bright_b); }},
        {"-min confidence", [](const JoinCandidate& c) { return -std::min(c.conf_a, c.conf_b); }},
        {"round", [](const JoinCandidate& c) { return static_cast<double>(c.round); }}};
    int pool_good = 0;
    for (const auto& [c, g] : pool) pool_good += g;
    std::printf("  %zu pass every rule (%.3f right); right among the first 100 / 150 by:\n",
                pool.size(), pool.empty() ? 0.0 : static_cast<double>(pool_good) / pool.size());
    for (const auto& [name, f] : by) {
      auto sorted = pool;
      std::stable_sort(sorted.begin(), sorted.end(),
                       [&](const auto& x, const auto& y) { return f(*x.first) < f(*y.first); });
      std::printf("    %-16s", name);
      for (size_t top : {100, 150}) {
        const size_t m = std::min(top, sorted.size());
        int g = 0;
        for (size_t i = 0; i < m; ++i) g += sorted[i].second;
        std::printf(" %.3f", m ? static_cast<double>(g) / m : 0.0);
      }
      std::printf("\n");
    }
  }
  std::fclose(csv);
}

// purity CAPTURE [--len 40] [--grid 9]: per sensor, the wisps' run lengths,
// the purity of paths traced along the true orientation field and the
// oracle connection score (the top of this file).
void Purity(const std::filesystem::path& dir, int len, int grid) {
  const auto [info, truth] = ReadCaptureTruth(dir);
  const std::vector<int32_t>& wisp = truth.wisp_id;
  std::printf("%s: %lld strands, %d wisps\n", dir.string().c_str(),
              static_cast<long long>(truth.strands.NumStrands()),
              wisp.empty() ? 0 : *std::max_element(wisp.begin(), wisp.end()) + 1);
  std::printf("%-8s %6s %6s %8s %8s %8s %8s %7s\n", "sensor", "runR", "runC", "purity",
              "strands", "oracle", "pairs", "hairpx");
  for (const Sensor& sensor : info.sensors) {
    const TruthSensorImages t = ReadTruthSensor(dir / "truth", sensor);
    const cv::Mat& ids = t.strand_id;
    int64_t hair = 0;
    for (int y = 0; y < ids.rows; ++y)
      for (int x = 0; x < ids.cols; ++x)
        hair += static_cast<uint32_t>(ids.at<int32_t>(y, x)) != kNoStrand;
    constexpr int kBands = 6;  // purity by image row band (where wisps mix)
    std::vector<double> band_sum(kBands, 0);
    std::vector<int64_t> band_n(kBands, 0);
    double purity_sum = 0, strands_sum = 0;
    int64_t paths = 0, pairs = 0, same = 0;
    for (int y = grid / 2; y < ids.rows; y += grid)
      for (int x = grid / 2; x < ids.cols; x += grid) {
        const uint32_t id0 = static_cast<uint32_t>(ids.at<int32_t>(y, x));
        if (id0 == kNoStrand || !std::isfinite(t.orientation.at<float>(y, x))) continue;
        const Path p = Trace(t.orientation, ids, x, y, 2 * len, 1.0);
        if (static_cast<int>(p.strands.size()) < len) continue;
        std::map<int32_t, int> votes;
        std::set<uint32_t> distinct;
        for (int i = 0; i < len; ++i) {
          ++votes[p.strands[i] < wisp.size() ? wisp[p.strands[i]] : -1];
          distinct.insert(p.strands[i]);
        }
        int top = 0;
        for (const auto& [w, n] : votes) top = std::max(top, n);
        purity_sum += static_cast<double>(top) / len;
        band_sum[y * kBands / ids.rows] += static_cast<double>(top) / len;
        ++band_n[y * kBands / ids.rows];
        strands_sum += static_cast<double>(distinct.size());
        ++paths;
        if (static_cast<int>(p.strands.size()) == 2 * len) {
          const uint32_t a = MajorityStrand(p.strands, 0, len);
          const uint32_t b = MajorityStrand(p.strands, len, 2 * len);
          ++pairs;
          same += a < wisp.size() && b < wisp.size() && wisp[a] == wisp[b];
        }
      }
    std::printf("%-8s %6.1f %6.1f %8.3f %8.1f %8.3f %8lld %7lld\n", sensor.name.c_str(),
                MedianRun(ids, wisp, true), MedianRun(ids, wisp, false),
                paths ? purity_sum / paths : 0.0, paths ? strands_sum / paths : 0.0,
                pairs ? static_cast<double>(same) / pairs : 0.0, static_cast<long long>(pairs),
                static_cast<long long>(hair));
    std::printf("  purity by row band:");
    for (int b = 0; b < kBands; ++b)
      std::printf(" %.2f(%lld)", band_n[b] ? band_sum[b] / band_n[b] : 0.0,
                  static_cast<long long>(band_n[b]));
    std::printf("\n");
  }
}

}  // namespace
}  // namespace hairlab

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  CLI::App app("Diagnostics of the simulated wisps against the 2D pipeline: wisp visibility, "
               "joins and their cues, the computed hair mask (reads ground truth: for a person, "
               "not a benchmark).");
  app.require_subcommand(1);
  app.failure_message(CLI::FailureMessage::help);  // without a subcommand: list them
  std::string capture, recon, out, csv, sensor, prefix, in, color, truth_mask, recon_mask;
  std::vector<std::string> captures, sets;
  int len = 40, grid = 9, count = 4;
  double max_purity = 0.6, scale = 1.0;
  std::vector<int> box;
  std::function<void()> run;
  auto capture_arg = [&](CLI::App* c) {
    c->add_option("CAPTURE", capture, "simulated capture folder (with truth/)")
        ->required()
        ->check(CLI::ExistingDirectory);
  };
  auto recon_arg = [&](CLI::App* c) {
    c->add_option("RECON", recon, "reconstruction folder of that capture")
        ->required()
        ->check(CLI::ExistingDirectory);
  };
  auto sets_arg = [&](CLI::App* c, const char* what) {
    c->add_option("--set", sets, what)->take_all();
  };

  CLI::App* purity = app.add_subcommand("purity", "wisp run lengths, path purity and the oracle "
                                                  "connection score per sensor");
  capture_arg(purity);
  purity->add_option("--len", len, "path length, pixels")->capture_default_str()->check(
      CLI::Range(2, 10000));
  purity->add_option("--grid", grid, "spacing of the paths' starting pixels")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000));
  purity->callback([&] { run = [&] { hairlab::Purity(capture, len, grid); }; });

  CLI::App* joins = app.add_subcommand("joins", "each 2D connection scored as eval does, binned "
                                                "by its segments' purity, turn, gap and depth step");
  capture_arg(joins);
  recon_arg(joins);
  joins->callback([&] { run = [&] { hairlab::Joins(capture, recon); }; });

  CLI::App* joinclass = app.add_subcommand(
      "joinclass", "the wrong 2D connections in classes (mixed, pure of two wisps, off hair, "
                   "evaluation artefact)");
  capture_arg(joinclass);
  recon_arg(joinclass);
  joinclass->add_option("OUT_CSV", csv, "one row per join (optional)");
  joinclass->callback([&] { run = [&] { hairlab::JoinClass(capture, recon, csv); }; });

  CLI::App* cues = app.add_subcommand(
      "cues", "runs the 2D pipeline and writes every candidate join with its cues and truth "
              "label; prints how well each cue ranks right joins first");
  capture_arg(cues);
  cues->add_option("OUT_CSV", csv, "one row per candidate join")->required();
  sets_arg(cues, "2D pipeline option, dotted.key=value (repeatable)");
  cues->callback([&] { run = [&] { hairlab::Cues(capture, csv, sets); }; });

  CLI::App* segcues = app.add_subcommand(
      "segcues", "per segment, its wisp purity beside colour, depth and field cues");
  capture_arg(segcues);
  recon_arg(segcues);
  segcues->callback([&] { run = [&] { hairlab::SegCues(capture, recon); }; });

  CLI::App* showseg = app.add_subcommand(
      "showseg", "PNG crops (colour with the segment | true wisp map) of impure segments");
  capture_arg(showseg);
  recon_arg(showseg);
  showseg->add_option("SENSOR", sensor, "sensor name")->required();
  showseg->add_option("OUT_PREFIX", prefix, "crops go to OUT_PREFIX<k>.png")->required();
  showseg->add_option("--max-purity", max_purity, "segments below this purity are shown")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  showseg->add_option("--count", count, "how many crops")->capture_default_str()->check(
      CLI::Range(1, 10000));
  showseg->callback([&] {
    run = [&] { hairlab::ShowSeg(capture, recon, sensor, prefix, max_purity, count); };
  });

  CLI::App* maskeval = app.add_subcommand(
      "maskeval", "the computed hair mask against the truth per sensor (IoU, errors by distance "
                  "to the outline), with diff images");
  maskeval->add_option("OUT_DIR", out, "folder for the images (created)")->required();
  maskeval->add_option("CAPTURE", captures, "simulated capture folders")
      ->required()
      ->check(CLI::ExistingDirectory);
  sets_arg(maskeval, "hair mask option (MaskOptions key=value, repeatable)");
  maskeval->callback([&] { run = [&] { hairlab::MaskEval(out, captures, sets); }; });

  CLI::App* maskcues = app.add_subcommand(
      "maskcues", "the computed hair mask's true and false pixels by IR and depth cues");
  maskcues->add_option("CAPTURE", captures, "simulated capture folders")
      ->required()
      ->check(CLI::ExistingDirectory);
  sets_arg(maskcues, "hair mask option (MaskOptions key=value, repeatable)");
  maskcues->callback([&] { run = [&] { hairlab::MaskCues(captures, sets); }; });

  CLI::App* maskdiff = app.add_subcommand(
      "maskdiff", "false positives (blue) and misses (red) of a hair mask over the color image");
  maskdiff->add_option("TRUTH_MASK", truth_mask, "true hair mask (PNG)")
      ->required()
      ->check(CLI::ExistingFile);
  maskdiff->add_option("RECON_MASK", recon_mask, "computed hair mask (PNG)")
      ->required()
      ->check(CLI::ExistingFile);
  maskdiff->add_option("COLOR", color, "color image")->required()->check(CLI::ExistingFile);
  maskdiff->add_option("OUT_PNG", out, "image to write")->required();
  maskdiff->callback(
      [&] { run = [&] { hairlab::MaskDiff(truth_mask, recon_mask, color, out); }; });

  CLI::App* crop = app.add_subcommand("crop", "a PNG crop of an image");
  crop->add_option("IN", in, "image to crop")->required()->check(CLI::ExistingFile);
  crop->add_option("OUT_PNG", out, "image to write")->required();
  crop->add_option("BOX", box, "X Y W H, pixels")->required()->expected(4);
  crop->add_option("--scale", scale, "resize factor of the crop")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 100.0));
  crop->callback([&] {
    run = [&] { hairlab::Crop(in, out, cv::Rect(box[0], box[1], box[2], box[3]), scale); };
  });

  CLI11_PARSE(app, argc, argv);
  try {
    run();
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
