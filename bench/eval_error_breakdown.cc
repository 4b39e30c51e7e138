// bench_eval_error_breakdown CAPTURE RECON [HAIR ...]: where the predicted
// guides' mean error (eval's mean_error_pred_to_true_mm) comes from (for the
// 3D mean error target). Each HAIR file (default RECON/guides.hair; a
// relative name is taken inside RECON) is moved into the truth frame as
// `hairlab evaluate` does, sampled every 1 mm along each segment, and every
// sample's nearest true-sample distance is broken down
//   - as a histogram, with each bin's share of the samples and of the mean;
//   - by the length of the segment it lies on: lifted (consecutive lifted
//     points, <= 3 mm apart), joins (3-6.5 mm: short connections, merge
//     joins) and bridges (> 6.5 mm: long connections interpolate straight
//     across gaps of up to 12 cm);
//   - by cause, for the samples > 5 mm off: their depth against each
//     sensor's true (noise-free) depth along the sensor's ray, the sensor
//     whose true surface is nearest in depth deciding: on a true surface
//     (within 3 mm) that is hair or not hair (head, neck, wall: the color
//     camera's true hair mask), behind every sensor's surface (mixed depth,
//     the ToF bias into the hair volume) or in front of one (flying pixels).
//   - by strand: the strands' own mean errors (is the tail whole strands
//     off, or pieces of good ones?) and lengths; with BREAKDOWN_WORST=1 set,
//     the 25 worst strands, each with its depth against every sensor's true
//     depth, the true hair mask there and the true strand the color camera
//     sees at its middle (this is what found the strands lifted onto the
//     cheeks: the color camera sees a strand, the depth camera 5 cm beside it
//     sees the skin behind);
//   - with BREAKDOWN_DEPTH=1, per sensor, the measured depth of the true hair
//     pixels against the true depth, by window plane-fit rms and by the share
//     of non-hair pixels around them (whether those tests single out the
//     pixels far off).
// The cause classes are a heuristic (the nearest sensor surface decides) and
// read the true first surface at a pixel centre, which on sparse hair is
// often a fibre behind: take them as hints.
// A diagnostic for a person, not a benchmark: it reads ground truth.
//
//   bench_eval_error_breakdown CAPTURE RECON [guides.hair ...]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "core/capture.h"
#include "core/error.h"
#include "core/hair_io.h"
#include "core/image_io.h"
#include "core/sensor.h"
#include "core/truth.h"
#include "eval/point_matcher.h"
#include "eval/strand_metrics.h"
#include "recon/point_cloud.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

struct SensorTruth {
  Sensor sensor;  // with the true pose
  cv::Mat depth;  // true depth, depth camera
  cv::Mat hair;   // true hair mask, color camera
  cv::Mat ids;    // true strand id per color pixel
};

enum Cause { kOnHair, kOnOther, kBehind, kInFront, kUnseen, kNumCauses };
const char* kCauseNames[kNumCauses] = {"on a true hair surface", "on a true non-hair surface",
                                       "behind every true surface", "in front of a true surface",
                                       "seen by no sensor"};

// Depth of p against each sensor's true first surface: the sensor whose
// surface is nearest in depth decides.
Cause Classify(const Eigen::Vector3f& p, const std::vector<SensorTruth>& sensors,
               double* best_d_out) {
  double best = 1e30;
  int best_s = -1;
  Eigen::Vector3d best_pd;
  for (size_t s = 0; s < sensors.size(); ++s) {
    const Sensor& sn = sensors[s].sensor;
    const Eigen::Vector3d pd = sn.world_from_depth.Inverse() * p.cast<double>();
    if (pd.z() < 0.1) continue;
    const Eigen::Vector2d px = sn.depth_camera.Project(pd);
    if (!sn.depth_camera.Contains(px)) continue;
    const float zt = sensors[s].depth.at<float>(static_cast<int>(std::lround(px.y())),
                                                static_cast<int>(std::lround(px.x())));
    if (zt <= 0) continue;
    const double d = pd.z() - zt;
    if (std::abs(d) < std::abs(best)) best = d, best_s = static_cast<int>(s), best_pd = pd;
  }
  *best_d_out = best;
  if (best_s < 0) return kUnseen;
  if (std::abs(best) <= 0.003) {
    const Sensor& sn = sensors[best_s].sensor;
    const Eigen::Vector3d pc = sn.color_from_depth * best_pd;
    const Eigen::Vector2d cx = sn.color_camera.Project(pc);
    if (!sn.color_camera.Contains(cx)) return kOnOther;
    return sensors[best_s].hair.at<uint8_t>(static_cast<int>(std::lround(cx.y())),
                                             static_cast<int>(std::lround(cx.x()))) != 0
               ? kOnHair
               : kOnOther;
  }
  return best > 0 ? kBehind : kInFront;
}

const HairModel* truth_hair = nullptr;

void Report(const std::string& name, const HairModel& pred, const StrandMetricsTruth& truth,
            const std::vector<SensorTruth>& sensors) {
  // Samples every 1 mm along each segment, tagged by segment length.
  StrandSamples q;
  std::vector<float> seg_len;
  for (int64_t s = 0; s < pred.NumStrands(); ++s) {
    const auto p = pred.Strand(s);
    for (size_t k = 1; k < p.size(); ++k) {
      const Eigen::Vector3f d = p[k] - p[k - 1];
      const float len = d.norm();
      if (len <= 0) continue;
      const int n = std::max(1, static_cast<int>(std::ceil(len / 1e-3f)));
      for (int j = 0; j < n; ++j) {
        q.points.push_back(p[k - 1] + d * (static_cast<float>(j) / n));
        q.tangents.push_back(d / len);
        q.weights.push_back(len / n);
        q.strand.push_back(static_cast<int32_t>(s));
        seg_len.push_back(len);
      }
    }
    q.offsets.push_back(q.NumPoints());
  }
  const SampleMatches m = MatchStrandSamples(q, truth.index(), SampleMatcherOptions(), false);
  const int64_t n = q.NumPoints();
  // Weighted by the arc length each sample stands for, as eval's 1 mm samples.
  const std::vector<float>& w = q.weights;
  double sum = 0, wsum = 0;
  for (int64_t i = 0; i < n; ++i) sum += w[i] * m.nearest_m[i], wsum += w[i];
  std::printf("\n== %s: %lld strands, %lld samples, mean %.3f mm\n", name.c_str(),
              static_cast<long long>(pred.NumStrands()), static_cast<long long>(n),
              1e3 * sum / wsum);
  const double edges[] = {0, 1, 2, 3, 5, 10, 20, 50, 1e9};
  std::printf("  error bin (mm)   samples   share of mean\n");
  for (int b = 0; b + 1 < 9; ++b) {
    double c = 0, s = 0;
    for (int64_t i = 0; i < n; ++i) {
      const double e = m.nearest_m[i];
      if (e * 1e3 >= edges[b] && e * 1e3 < edges[b + 1]) c += w[i], s += w[i] * e;
    }
    std::printf("  [%4g, %4g)   %7.1f %%   %7.1f %%\n", edges[b], edges[b + 1] > 1e8 ? 999 : edges[b + 1],
                100.0 * c / wsum, 100.0 * s / sum);
  }
  const char* cls[3] = {"lifted (seg <= 3 mm)", "joins (3-6.5 mm)", "bridges (> 6.5 mm)"};
  std::printf("  by segment         samples   mean mm   share of mean   >5mm samples\n");
  for (int c = 0; c < 3; ++c) {
    double cnt = 0, far = 0, s = 0;
    for (int64_t i = 0; i < n; ++i) {
      const int k = seg_len[i] <= 3e-3f ? 0 : (seg_len[i] <= 6.5e-3f ? 1 : 2);
      if (k != c) continue;
      cnt += w[i], s += w[i] * m.nearest_m[i];
      if (m.nearest_m[i] > 5e-3f) far += w[i];
    }
    std::printf("  %-20s %7.1f %%  %7.3f   %7.1f %%   %7.1f %%\n", cls[c], 100.0 * cnt / wsum,
                cnt ? 1e3 * s / cnt : 0.0, 100.0 * s / sum, cnt ? 100.0 * far / cnt : 0.0);
  }
  // Per strand: is the tail whole strands off, or pieces of good strands?
  {
    const int64_t ns = pred.NumStrands();
    std::vector<double> se(ns, 0), sl(ns, 0), sfar(ns, 0);
    for (int64_t i = 0; i < n; ++i) {
      const int s = q.strand[i];
      se[s] += w[i] * m.nearest_m[i], sl[s] += w[i];
      if (m.nearest_m[i] > 5e-3f) sfar[s] += w[i];
    }
    const double cuts[] = {0, 2e-3, 3e-3, 5e-3, 10e-3, 1e9};
    std::printf("  strands by their own mean error: length share, share of the whole mean, "
                "their >5mm length\n");
    for (int c = 0; c < 5; ++c) {
      double l = 0, e = 0, f = 0;
      int cnt = 0;
      for (int64_t s = 0; s < ns; ++s) {
        if (sl[s] <= 0) continue;
        const double me = se[s] / sl[s];
        if (me < cuts[c] || me >= cuts[c + 1]) continue;
        l += sl[s], e += se[s], f += sfar[s], ++cnt;
      }
      std::printf("    mean in [%g, %g) mm: %4d strands, %5.1f %% of length, %5.1f %% of mean, "
                  "%5.1f m > 5 mm\n",
                  cuts[c] * 1e3, cuts[c + 1] > 1e8 ? 999 : cuts[c + 1] * 1e3, cnt, 100 * l / wsum,
                  100 * e / sum, f);
    }
    // The worst strands (length > 2 cm): where they are against each sensor's
    // true depth (median of point depth - true depth over the samples the
    // sensor sees, and the share of those on the true hair mask).
    if (std::getenv("BREAKDOWN_WORST")) {
      std::vector<int64_t> order;
      for (int64_t s = 0; s < ns; ++s)
        if (sl[s] > 0.02) order.push_back(s);
      std::sort(order.begin(), order.end(),
                [&](int64_t a, int64_t b) { return se[a] / sl[a] > se[b] / sl[b]; });
      for (size_t o = 0; o < std::min<size_t>(order.size(), 25); ++o) {
        const int64_t s = order[o];
        Eigen::Vector3d c = Eigen::Vector3d::Zero();
        int cnt = 0;
        std::printf("    strand %lld: %.0f mm long, mean %.1f mm", static_cast<long long>(s),
                    sl[s] * 1e3, 1e3 * se[s] / sl[s]);
        for (size_t si = 0; si < sensors.size(); ++si) {
          std::vector<double> d;
          int on_hair = 0;
          const Sensor& sn = sensors[si].sensor;
          for (int64_t i = q.offsets[s]; i < q.offsets[s + 1]; ++i) {
            const Eigen::Vector3d pd = sn.world_from_depth.Inverse() * q.points[i].cast<double>();
            if (si == 0) c += q.points[i].cast<double>(), ++cnt;
            if (pd.z() < 0.1) continue;
            const Eigen::Vector2d px = sn.depth_camera.Project(pd);
            if (!sn.depth_camera.Contains(px)) continue;
            const float zt = sensors[si].depth.at<float>(static_cast<int>(std::lround(px.y())),
                                                         static_cast<int>(std::lround(px.x())));
            if (zt <= 0) continue;
            d.push_back(pd.z() - zt);
            const Eigen::Vector2d cx = sn.color_camera.Project(sn.color_from_depth * pd);
            if (sn.color_camera.Contains(cx))
              on_hair += sensors[si].hair.at<uint8_t>(static_cast<int>(std::lround(cx.y())),
                                                      static_cast<int>(std::lround(cx.x()))) != 0;
          }
          if (d.empty()) continue;
          // The true strand the color camera sees at the middle sample, and how
          // far the sample is from it.
          {
            const int64_t i = (q.offsets[s] + q.offsets[s + 1]) / 2;
            const Eigen::Vector3d pd = sn.world_from_depth.Inverse() * q.points[i].cast<double>();
            if (pd.z() > 0.1) {
              const Eigen::Vector2d cx = sn.color_camera.Project(sn.color_from_depth * pd);
              if (sn.color_camera.Contains(cx)) {
                const uint32_t id = static_cast<uint32_t>(sensors[si].ids.at<int32_t>(
                    static_cast<int>(std::lround(cx.y())), static_cast<int>(std::lround(cx.x()))));
                if (id != kNoStrand && truth_hair && id < truth_hair->NumStrands()) {
                  double best = 1e9;
                  for (const auto& tp : truth_hair->Strand(id))
                    best = std::min(best, static_cast<double>((tp - q.points[i]).norm()));
                  std::printf(" [%s sees strand %u at %.1f mm]", sn.name.c_str(), id, best * 1e3);
                }
              }
            }
          }
          std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
          std::printf(" | %s dz %+.1f hair %.0f%%", sn.name.c_str(), 1e3 * d[d.size() / 2],
                      100.0 * on_hair / d.size());
        }
        c /= std::max(1, cnt);
        std::printf(" | at (%.3f %.3f %.3f)\n", c.x(), c.y(), c.z());
      }
    }
    // Strand length against error.
    const double lcuts[] = {0, 0.02, 0.05, 0.1, 0.2, 1e9};
    for (int c = 0; c < 5; ++c) {
      double l = 0, e = 0;
      int cnt = 0;
      for (int64_t s = 0; s < ns; ++s) {
        if (sl[s] < lcuts[c] || sl[s] >= lcuts[c + 1]) continue;
        l += sl[s], e += se[s], ++cnt;
      }
      std::printf("    length in [%g, %g) mm: %4d strands, %5.1f %% of length, mean %.2f mm\n",
                  lcuts[c] * 1e3, lcuts[c + 1] > 1e8 ? 9999 : lcuts[c + 1] * 1e3, cnt,
                  100 * l / wsum, l > 0 ? 1e3 * e / l : 0.0);
    }
  }
  // Causes of the lifted samples' tail, and of all samples'.
  for (int only_lifted = 1; only_lifted >= 0; --only_lifted) {
    double cnt[kNumCauses] = {}, tail = 0;
    double s[kNumCauses] = {}, dsum[kNumCauses] = {};
    for (int64_t i = 0; i < n; ++i) {
      if (m.nearest_m[i] <= 5e-3f) continue;
      if (only_lifted && seg_len[i] > 3e-3f) continue;
      double d = 0;
      const Cause c = Classify(q.points[i], sensors, &d);
      cnt[c] += w[i], tail += w[i], s[c] += w[i] * m.nearest_m[i], dsum[c] += w[i] * d;
    }
    std::printf("  causes of the %s samples > 5 mm (%.1f m of strand):\n",
                only_lifted ? "lifted" : "all", tail);
    for (int c = 0; c < kNumCauses; ++c)
      if (cnt[c])
        std::printf("    %-30s %6.1f %% of them, %6.1f %% of the whole mean, mean depth off %+.1f mm\n",
                    kCauseNames[c], 100.0 * cnt[c] / tail, 100.0 * s[c] / sum,
                    1e3 * dsum[c] / cnt[c]);
  }
  // Depth against the nearest true surface, all lifted samples (ToF bias).
  {
    std::vector<double> ds;
    for (int64_t i = 0; i < n; i += 7) {
      if (seg_len[i] > 3e-3f) continue;
      double d = 0;
      if (Classify(q.points[i], sensors, &d) != kUnseen) ds.push_back(d);
    }
    if (!ds.empty()) {
      std::sort(ds.begin(), ds.end());
      std::printf("  lifted samples' depth off the nearest true surface (mm): p10 %+.1f  p50 %+.1f  "
                  "p90 %+.1f\n",
                  1e3 * ds[ds.size() / 10], 1e3 * ds[ds.size() / 2], 1e3 * ds[ds.size() * 9 / 10]);
    }
  }
}

// Per sensor, the measured depth (depth.png + the capture's depth offset, the
// flying-pixel filter) against the true depth at the depth pixels whose color
// projection is true hair: how far off, and whether the window plane-fit rms
// (the mixed-depth test of ICP and lifting) singles out the pixels far off.
void DepthReport(const fs::path& cap, const CaptureInfo& info,
                 const std::vector<SensorTruth>& sensors) {
  for (size_t si = 0; si < sensors.size(); ++si) {
    const Sensor& sn = info.sensors[si];
    const SensorFrames frames = ReadSensorFrames(cap, sn);
    const SensorCloud cloud = BuildSensorCloud(sn, frames, PointCloudOptions());
    const cv::Mat rms = WindowPlaneFitRms(cloud.points_depth, 2);
    const double edges[] = {0, 1, 1.5, 2, 2.5, 3, 4, 6, 1e9};
    int64_t cnt[8] = {}, far[8] = {}, total = 0, total_far = 0, behind = 0;
    std::vector<double> errs;
    for (int y = 0; y < cloud.points_depth.rows; ++y)
      for (int x = 0; x < cloud.points_depth.cols; ++x) {
        const cv::Vec3f p = cloud.points_depth.at<cv::Vec3f>(y, x);
        const float zt = sensors[si].depth.at<float>(y, x);
        if (std::isnan(p[2]) || zt <= 0) continue;
        const Eigen::Vector3d pc = sn.color_from_depth * Eigen::Vector3d(p[0], p[1], p[2]);
        const Eigen::Vector2d c = sn.color_camera.Project(pc);
        if (!sn.color_camera.Contains(c)) continue;
        if (!sensors[si].hair.at<uint8_t>(static_cast<int>(std::lround(c.y())),
                                          static_cast<int>(std::lround(c.x()))))
          continue;
        const double e = p[2] - zt;
        errs.push_back(e);
        const double r = rms.at<double>(y, x) * 1e3;
        int b = 0;
        while (b < 7 && !(r < edges[b + 1])) ++b;
        ++cnt[b], ++total;
        if (std::abs(e) > 0.005) ++far[b], ++total_far, behind += e > 0;
      }
    // The same pixels by the share of non-hair (true mask) color pixels within
    // a window around the pixel's color projection.
    for (const int rad : {3, 6, 10}) {
      const double sedges[] = {0, 1e-9, 0.05, 0.1, 0.2, 0.35, 0.5, 1.01};
      int64_t sc[7] = {}, sf[7] = {}, st = 0;
      const cv::Mat& hm = sensors[si].hair;
      for (int y = 0; y < cloud.points_depth.rows; ++y)
        for (int x = 0; x < cloud.points_depth.cols; ++x) {
          const cv::Vec3f p = cloud.points_depth.at<cv::Vec3f>(y, x);
          const float zt = sensors[si].depth.at<float>(y, x);
          if (std::isnan(p[2]) || zt <= 0) continue;
          const Eigen::Vector2d c =
              sn.color_camera.Project(sn.color_from_depth * Eigen::Vector3d(p[0], p[1], p[2]));
          if (!sn.color_camera.Contains(c)) continue;
          const int cx = static_cast<int>(std::lround(c.x())), cy = static_cast<int>(std::lround(c.y()));
          if (!hm.at<uint8_t>(cy, cx)) continue;
          int all = 0, off = 0;
          for (int dy = -rad; dy <= rad; ++dy)
            for (int dx = -rad; dx <= rad; ++dx) {
              const int qx = cx + dx, qy = cy + dy;
              if (qx < 0 || qy < 0 || qx >= hm.cols || qy >= hm.rows) continue;
              ++all, off += hm.at<uint8_t>(qy, qx) == 0;
            }
          const double share = static_cast<double>(off) / all;
          int b = 0;
          while (b < 6 && !(share < sedges[b + 1])) ++b;
          ++sc[b], ++st;
          if (std::abs(p[2] - zt) > 0.005) ++sf[b];
        }
      std::printf("  non-hair share within %d color px: ", rad);
      for (int b = 0; b < 7; ++b)
        std::printf(" [%g,%g) %.1f%% far %.0f%% |", sedges[b], sedges[b + 1], 100.0 * sc[b] / st,
                    sc[b] ? 100.0 * sf[b] / sc[b] : 0.0);
      std::printf("\n");
    }
    if (errs.empty()) continue;
    std::sort(errs.begin(), errs.end());
    auto pct = [&](double q) { return 1e3 * errs[static_cast<size_t>(q * (errs.size() - 1))]; };
    std::printf("\n== %s: %lld hair depth pixels, measured - true depth (mm): p5 %+.1f p25 %+.1f "
                "p50 %+.1f p75 %+.1f p95 %+.1f; |err| > 5 mm: %.1f %% (%.0f %% of them behind)\n",
                sn.name.c_str(), static_cast<long long>(total), pct(0.05), pct(0.25), pct(0.5),
                pct(0.75), pct(0.95), 100.0 * total_far / total,
                total_far ? 100.0 * behind / total_far : 0.0);
    std::printf("  window fit rms (mm)   pixels   of them |err| > 5 mm   share of all > 5 mm\n");
    for (int b = 0; b < 8; ++b)
      std::printf("  [%4g, %4g)          %5.1f %%   %5.1f %%              %5.1f %%\n", edges[b],
                  edges[b + 1] > 1e8 ? 999 : edges[b + 1], 100.0 * cnt[b] / total,
                  cnt[b] ? 100.0 * far[b] / cnt[b] : 0.0,
                  total_far ? 100.0 * far[b] / total_far : 0.0);
  }
}

int Main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s CAPTURE RECON [HAIR ...]\n", argv[0]);
    return 2;
  }
  const fs::path cap = argv[1], recon = argv[2];
  const CaptureInfo info = ReadCaptureInfo(cap);
  const RigPoses true_rig = ReadRigPoses(cap / "truth" / "rig.json");
  const RigPoses est_rig = ReadRigPoses(recon / "rig.json");
  const Rigid3 truth_from_recon =
      true_rig.sensors.at(info.reference_sensor).world_from_depth *
      est_rig.sensors.at(info.reference_sensor).world_from_depth.Inverse();
  std::vector<SensorTruth> sensors;
  for (Sensor s : info.sensors) {
    s.world_from_depth = true_rig.sensors.at(s.name).world_from_depth;
    const TruthSensorImages t = ReadTruthSensor(cap / "truth", s);
    sensors.push_back({s, t.depth_m, t.hair_mask, t.strand_id});
  }
  if (std::getenv("BREAKDOWN_DEPTH")) DepthReport(cap, info, sensors);
  const TruthStrands ts = ReadTruthStrands(cap / "truth");
  const StrandMetricsTruth truth(ts.strands, {});
  truth_hair = &ts.strands;
  std::vector<std::string> files;
  for (int i = 3; i < argc; ++i) files.push_back(argv[i]);
  if (files.empty()) files.push_back("guides.hair");
  for (const std::string& f : files) {
    const fs::path p = fs::path(f).is_absolute() ? fs::path(f) : recon / f;
    HairModel pred = ReadHair(p);
    pred.Transform(truth_from_recon);
    Report(p.string(), pred, truth, sensors);
  }
  return 0;
}

}  // namespace
}  // namespace hairlab

int main(int argc, char** argv) {
  try {
    return hairlab::Main(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
