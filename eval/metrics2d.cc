#include "eval/metrics2d.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <tuple>
#include <unordered_set>

#include "core/error.h"
#include "core/math.h"
#include "eval/strand_metrics.h"

namespace hairlab {

double OrientationDifferenceDeg(double a_rad, double b_rad) {
  double d = std::fmod(std::abs(a_rad - b_rad), std::numbers::pi);
  d = std::min(d, std::numbers::pi - d);
  return Degrees(d);
}

std::vector<cv::Point> RasterizePolyline(std::span<const Eigen::Vector2f> polyline, int width,
                                         int height) {
  std::vector<cv::Point> out;
  std::unordered_set<int64_t> seen;
  auto visit = [&](const Eigen::Vector2d& p) {
    const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
    if (x < 0 || y < 0 || x >= width || y >= height) return;
    if (seen.insert(int64_t{y} * width + x).second) out.emplace_back(x, y);
  };
  for (size_t i = 0; i < polyline.size(); ++i) {
    const Eigen::Vector2d b = polyline[i].cast<double>();
    if (i == 0) {
      visit(b);
      continue;
    }
    const Eigen::Vector2d a = polyline[i - 1].cast<double>();
    const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm())));
    for (int k = 1; k <= steps; ++k) visit(a + (b - a) * (static_cast<double>(k) / steps));
  }
  return out;
}

std::vector<int32_t> WispsByRootGrid(const HairModel& hair, double cell_mm) {
  HAIRLAB_CHECK(cell_mm > 0, "WispsByRootGrid: cell_mm must be positive, got ", cell_mm);
  std::map<std::tuple<int64_t, int64_t, int64_t>, int32_t> ids;
  std::vector<int32_t> out(hair.NumStrands(), -1);
  const double cell = cell_mm * 1e-3;
  for (int64_t s = 0; s < hair.NumStrands(); ++s) {
    if (hair.StrandSize(s) == 0) continue;
    const Eigen::Vector3f& r = hair.Strand(s)[0];
    const auto key = std::make_tuple(static_cast<int64_t>(std::floor(r.x() / cell)),
                                     static_cast<int64_t>(std::floor(r.y() / cell)),
                                     static_cast<int64_t>(std::floor(r.z() / cell)));
    auto it = ids.emplace(key, static_cast<int32_t>(ids.size())).first;
    out[s] = it->second;
  }
  return out;
}

namespace {

bool IsHair(const cv::Mat& mask, int x, int y) { return mask.at<uint8_t>(y, x) >= 128; }

void CheckSize(const cv::Mat& image, const cv::Mat& like, const char* what) {
  HAIRLAB_CHECK(image.cols == like.cols && image.rows == like.rows, what, " is ", image.cols, "x",
                image.rows, ", the truth's is ", like.cols, "x", like.rows);
}

// Most frequent true strand id over a segment's pixels; -1 when none.
int64_t MajorityStrand(const Segment2D& segment, const cv::Mat& strand_id) {
  std::map<uint32_t, int64_t> votes;
  for (const cv::Point& p : RasterizePolyline(segment.polyline, strand_id.cols, strand_id.rows)) {
    const uint32_t id = static_cast<uint32_t>(strand_id.at<int32_t>(p.y, p.x));
    if (id != kNoStrand) ++votes[id];
  }
  int64_t best = -1, best_votes = 0;
  for (const auto& [id, n] : votes)  // ascending ids: ties keep the lower
    if (n > best_votes) {
      best = id;
      best_votes = n;
    }
  return best;
}

}  // namespace

SensorMetrics2D ComputeSensorMetrics2D(const SensorPrediction2D& prediction,
                                       const TruthSensorImages& truth,
                                       std::span<const int32_t> wisp_of_strand) {
  SensorMetrics2D m;
  const cv::Mat& true_mask = truth.hair_mask;
  HAIRLAB_CHECK(true_mask.type() == CV_8UC1, "the true hair mask must be 8-bit");
  if (!prediction.orientation.empty()) {
    HAIRLAB_CHECK(prediction.orientation.type() == CV_32FC1,
                  "the estimated orientation must be one float channel");
    CheckSize(prediction.orientation, true_mask, "the estimated orientation map");
    CheckSize(truth.orientation, true_mask, "the true orientation map");
    std::vector<float> errors;
    for (int y = 0; y < true_mask.rows; ++y)
      for (int x = 0; x < true_mask.cols; ++x) {
        if (!IsHair(true_mask, x, y)) continue;
        const float t = truth.orientation.at<float>(y, x), e = prediction.orientation.at<float>(y, x);
        if (!std::isfinite(t) || !std::isfinite(e)) continue;
        errors.push_back(static_cast<float>(OrientationDifferenceDeg(e, t)));
      }
    m.orientation_pixels = static_cast<int64_t>(errors.size());
    if (!errors.empty()) {
      double sum = 0;
      int64_t below = 0;
      for (float e : errors) {
        sum += e;
        below += e < 10.0f;
      }
      m.orientation_mean_deg = sum / errors.size();
      m.orientation_share_below_10 = static_cast<double>(below) / errors.size();
      m.orientation_median_deg = Median(errors);
    }
  }
  if (!prediction.mask.empty()) {
    HAIRLAB_CHECK(prediction.mask.type() == CV_8UC1, "the estimated mask must be 8-bit");
    CheckSize(prediction.mask, true_mask, "the estimated mask");
    int64_t inter = 0, uni = 0;
    for (int y = 0; y < true_mask.rows; ++y)
      for (int x = 0; x < true_mask.cols; ++x) {
        const bool a = IsHair(prediction.mask, x, y), b = IsHair(true_mask, x, y);
        inter += a && b;
        uni += a || b;
      }
    if (uni > 0) m.mask_iou = static_cast<double>(inter) / uni;
  }
  if (prediction.strands2d != nullptr) {
    const Strands2D& s2 = *prediction.strands2d;
    int64_t on = 0, total = 0;
    for (const Strand2D& strand : s2.strands)
      for (const cv::Point& p : RasterizePolyline(strand.polyline, true_mask.cols, true_mask.rows)) {
        ++total;
        on += IsHair(true_mask, p.x, p.y);
      }
    if (total > 0) m.strands2d_on_hair_share = static_cast<double>(on) / total;
    m.connections = s2.NumConnections();
    std::map<int, int32_t> segment_wisp;  // segment id -> wisp, -1 none
    const bool has_ids = !truth.strand_id.empty();
    if (has_ids) CheckSize(truth.strand_id, true_mask, "the true strand id map");
    for (const Segment2D& seg : s2.segments) {
      int32_t wisp = -1;
      if (has_ids) {
        const int64_t strand = MajorityStrand(seg, truth.strand_id);
        if (strand >= 0 && strand < static_cast<int64_t>(wisp_of_strand.size()))
          wisp = wisp_of_strand[strand];
      }
      segment_wisp[seg.id] = wisp;
    }
    int64_t connections = 0, correct = 0;
    for (const Strand2D& strand : s2.strands)
      for (size_t k = 1; k < strand.segment_ids.size(); ++k) {
        ++connections;
        const auto a = segment_wisp.find(strand.segment_ids[k - 1]);
        const auto b = segment_wisp.find(strand.segment_ids[k]);
        if (a != segment_wisp.end() && b != segment_wisp.end() && a->second >= 0 &&
            a->second == b->second)
          ++correct;
      }
    if (connections > 0) m.connection_correct_share = static_cast<double>(correct) / connections;
  }
  return m;
}

Json SensorMetrics2D::ToJson() const {
  Json j = Json::object();
  j["orientation_error_deg"] = {{"mean", OptionalToJson(orientation_mean_deg)},
                                {"median", OptionalToJson(orientation_median_deg)},
                                {"share_below_10", OptionalToJson(orientation_share_below_10)}};
  j["mask_iou"] = OptionalToJson(mask_iou);
  j["strands2d_on_hair_share"] = OptionalToJson(strands2d_on_hair_share);
  j["connections"] = connections ? Json(*connections) : Json(nullptr);
  j["connection_correct_share"] = OptionalToJson(connection_correct_share);
  return j;
}

}  // namespace hairlab
