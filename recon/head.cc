#include "recon/head.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/log.h"
#include "core/math.h"
#include "recon/hair_mask.h"

namespace hairlab {
namespace {

// Points (depth camera frame, metres) and normals of the depth image, on a
// grid of every `step`-th pixel; normal (0, 0, 0) where there is none.
struct DepthSurface {
  int width = 0, height = 0, step = 1;
  std::vector<Eigen::Vector3f> points;   // (0, 0, 0): no measurement in range
  std::vector<Eigen::Vector3f> normals;  // unit, towards the camera
  std::vector<float> area;               // surface area of the grid cell, m^2
  int64_t valid = 0;
  const Eigen::Vector3f& P(int x, int y) const { return points[static_cast<size_t>(y) * width + x]; }
};

// Window sums of the masked coordinates and their products (box filters).
DepthSurface MeasureSurface(const Sensor& sensor, const cv::Mat& depth_mm, const HeadLocatorOptions& o) {
  const CameraModel& dc = sensor.depth_camera;
  const std::vector<Eigen::Vector3f> rays = CachedPixelRays(dc);
  // Full-resolution points in range.
  cv::Mat ch[10];
  for (cv::Mat& c : ch) c = cv::Mat::zeros(depth_mm.size(), CV_64F);
  cv::Mat z(depth_mm.size(), CV_32F, cv::Scalar(0.f));
  for (int y = 0; y < depth_mm.rows; ++y) {
    const uint16_t* d = depth_mm.ptr<uint16_t>(y);
    for (int x = 0; x < depth_mm.cols; ++x) {
      if (d[x] == 0) continue;
      const double m = (d[x] + sensor.depth_offset_mm) * 1e-3;
      if (m < o.min_depth_m - o.max_radius_m || m > o.max_depth_m + o.max_radius_m) continue;
      const Eigen::Vector3d p = rays[static_cast<size_t>(y) * dc.width + x].cast<double>() * m;
      z.at<float>(y, x) = static_cast<float>(m);
      const double v[10] = {1,         p.x(),         p.y(),         p.z(),         p.x() * p.x(),
                            p.x() * p.y(), p.x() * p.z(), p.y() * p.y(), p.y() * p.z(), p.z() * p.z()};
      for (int k = 0; k < 10; ++k) ch[k].at<double>(y, x) = v[k];
    }
  }
  const int r = o.normal_radius_px;
  const cv::Size win(2 * r + 1, 2 * r + 1);
  for (cv::Mat& c : ch) cv::boxFilter(c, c, -1, win, cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
  DepthSurface s;
  s.step = 2;
  s.width = (depth_mm.cols + s.step - 1) / s.step;
  s.height = (depth_mm.rows + s.step - 1) / s.step;
  s.points.assign(static_cast<size_t>(s.width) * s.height, Eigen::Vector3f::Zero());
  s.normals.assign(s.points.size(), Eigen::Vector3f::Zero());
  s.area.assign(s.points.size(), 0.f);
  const double min_count = 0.5 * win.area();
  const double pixel_area = 1.0 / (dc.fx * dc.fy);
  for (int gy = 0; gy < s.height; ++gy)
    for (int gx = 0; gx < s.width; ++gx) {
      const int x = gx * s.step, y = gy * s.step;
      const float m = z.at<float>(y, x);
      if (m == 0.f) continue;
      const size_t i = static_cast<size_t>(gy) * s.width + gx;
      const Eigen::Vector3f p = rays[static_cast<size_t>(y) * dc.width + x] * m;
      s.points[i] = p;
      ++s.valid;
      const double n = ch[0].at<double>(y, x);
      if (n < min_count) continue;
      const Eigen::Vector3d mean(ch[1].at<double>(y, x) / n, ch[2].at<double>(y, x) / n,
                                 ch[3].at<double>(y, x) / n);
      // A window whose mean lies far from its centre straddles a depth step.
      if (std::abs(mean.z() - m) > o.max_depth_jump_m) continue;
      Eigen::Matrix3d c;
      c(0, 0) = ch[4].at<double>(y, x) / n - mean.x() * mean.x();
      c(0, 1) = c(1, 0) = ch[5].at<double>(y, x) / n - mean.x() * mean.y();
      c(0, 2) = c(2, 0) = ch[6].at<double>(y, x) / n - mean.x() * mean.z();
      c(1, 1) = ch[7].at<double>(y, x) / n - mean.y() * mean.y();
      c(1, 2) = c(2, 1) = ch[8].at<double>(y, x) / n - mean.y() * mean.z();
      c(2, 2) = ch[9].at<double>(y, x) / n - mean.z() * mean.z();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
      es.computeDirect(c);
      const double trace = es.eigenvalues().sum();
      if (!(trace > 0) || es.eigenvalues()(0) / trace > o.max_surface_variation) continue;
      Eigen::Vector3d nrm = es.eigenvectors().col(0);
      if (nrm.dot(p.cast<double>()) > 0) nrm = -nrm;  // towards the camera
      // Area of the grid cell on the surface: the pixel footprint over the
      // cosine of the viewing angle (capped: grazing cells are unreliable).
      const double cosv = std::max(0.2, -nrm.dot(p.cast<double>().normalized()));
      s.normals[i] = nrm.cast<float>();
      s.area[i] = static_cast<float>(s.step * s.step * pixel_area * m * m / cosv);
    }
  return s;
}

struct Candidate {
  Eigen::Vector3d centre{0, 0, 0};
  double radius = 0;
  double votes = 0;
  double coverage = 0, valid_share = 0, front_share = 0, ring_background = 0;
  double top_background = 0;  // the ring's upper half (image up) behind or unmeasured
  double image_y = 0;         // projected centre, depth px
  double covered_area = 0;  // m^2 of the surface on the sphere
  bool passed = false;
  std::string failure;
};

int64_t VoxelKey(int ix, int iy, int iz, int ir) {
  // 16 bits per axis (offset so negatives fit), 8 for the radius index.
  return (static_cast<int64_t>(ix + 32768) << 40) | (static_cast<int64_t>(iy + 32768) << 24) |
         (static_cast<int64_t>(iz + 32768) << 8) | ir;
}

std::vector<Candidate> VotePeaks(const DepthSurface& s, const HeadLocatorOptions& o,
                                 const std::vector<double>& radii) {
  std::unordered_map<int64_t, double> votes;
  votes.reserve(s.points.size());
  const double inv = 1.0 / o.vote_voxel_m;
  for (size_t i = 0; i < s.points.size(); ++i) {
    if (s.area[i] == 0.f) continue;
    const Eigen::Vector3d p = s.points[i].cast<double>(), n = s.normals[i].cast<double>();
    for (size_t k = 0; k < radii.size(); ++k) {
      const Eigen::Vector3d c = p - radii[k] * n;
      const double range = c.norm();
      if (range < o.min_depth_m || range > o.max_depth_m) continue;
      const int ix = static_cast<int>(std::floor(c.x() * inv)),
                iy = static_cast<int>(std::floor(c.y() * inv)),
                iz = static_cast<int>(std::floor(c.z() * inv));
      // A sphere's visible cap has an area of up to 2 pi R^2: normalising by
      // R^2 lets a small and a large head vote alike.
      votes[VoxelKey(ix, iy, iz, static_cast<int>(k))] += s.area[i] / (radii[k] * radii[k]);
    }
  }
  // The strongest voxels, then their 3x3x3 sums (same radius index).
  std::vector<std::pair<double, int64_t>> top;
  top.reserve(votes.size());
  for (const auto& [key, v] : votes) top.emplace_back(v, key);
  const size_t keep = std::min<size_t>(top.size(), 400);
  std::partial_sort(top.begin(), top.begin() + keep, top.end(),
                    [](const auto& a, const auto& b) { return a.first > b.first || (a.first == b.first && a.second < b.second); });
  top.resize(keep);
  std::vector<Candidate> peaks;
  for (const auto& [v0, key] : top) {
    const int ir = static_cast<int>(key & 0xff);
    const int iz = static_cast<int>((key >> 8) & 0xffff) - 32768;
    const int iy = static_cast<int>((key >> 24) & 0xffff) - 32768;
    const int ix = static_cast<int>((key >> 40) & 0xffff) - 32768;
    double sum = 0;
    Eigen::Vector3d weighted(0, 0, 0);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const auto it = votes.find(VoxelKey(ix + dx, iy + dy, iz + dz, ir));
          if (it == votes.end()) continue;
          sum += it->second;
          weighted += it->second * Eigen::Vector3d(ix + dx + 0.5, iy + dy + 0.5, iz + dz + 0.5);
        }
    Candidate c;
    c.centre = weighted / sum * o.vote_voxel_m;
    c.radius = radii[ir];
    c.votes = sum;
    peaks.push_back(c);
  }
  std::stable_sort(peaks.begin(), peaks.end(),
                   [](const Candidate& a, const Candidate& b) { return a.votes > b.votes; });
  std::vector<Candidate> chosen;
  for (const Candidate& c : peaks) {
    bool near = false;
    // One object: centres less than the smaller angular radius apart, seen
    // from the camera (the same cap fits a smaller sphere nearer or a larger
    // one farther).
    for (const Candidate& d : chosen)
      near = near || std::acos(std::clamp(c.centre.normalized().dot(d.centre.normalized()), -1.0,
                                          1.0)) < std::min(c.radius / c.centre.norm(),
                                                           d.radius / d.centre.norm());
    if (!near) chosen.push_back(c);
    if (static_cast<int>(chosen.size()) >= o.max_candidates) break;
  }
  return chosen;
}

// Fixed-radius refinement of the centre onto the points near the sphere,
// then the radius (kept in range).
void RefineSphere(const DepthSurface& s, const HeadLocatorOptions& o, Candidate* c) {
  for (int iter = 0; iter < 5; ++iter) {
    Eigen::Vector3d acc(0, 0, 0);
    double r_acc = 0;
    int n = 0;
    for (const Eigen::Vector3f& pf : s.points) {
      if (pf.z() == 0.f) continue;
      const Eigen::Vector3d p = pf.cast<double>();
      const Eigen::Vector3d d = p - c->centre;
      const double dist = d.norm();
      if (std::abs(dist - c->radius) > 2 * o.inlier_tolerance_m || dist == 0) continue;
      if (d.dot(p) > 0) continue;  // the far side cannot be seen
      acc += p - c->radius * d / dist;
      r_acc += dist;
      ++n;
    }
    if (n < 20) return;
    c->centre = acc / n;
    c->radius = std::clamp(r_acc / n, o.min_radius_m, o.max_radius_m);
  }
}

// Step 3's checks of one candidate on the depth image (grid resolution).
void CheckCandidate(const Sensor& sensor, const DepthSurface& s, const HeadLocatorOptions& o,
                    Candidate* c) {
  const CameraModel& dc = sensor.depth_camera;
  const double range = c->centre.norm();
  if (range < o.min_depth_m || range > o.max_depth_m || c->centre.z() <= c->radius) {
    c->failure = "out of range";
    return;
  }
  const Eigen::Vector2d q = dc.Project(c->centre);
  const double r_px = c->radius * dc.fx / c->centre.z() / s.step;
  const double gx0 = q.x() / s.step, gy0 = q.y() / s.step;
  const double cos_max = std::cos(o.max_normal_angle_deg * kPi / 180.0);
  int64_t on = 0, front = 0, behind = 0, unmeasured = 0, ring_bg = 0, ring_n = 0, top_bg = 0,
          top_n = 0;
  double covered = 0;
  const int reach = static_cast<int>(std::ceil(o.ring_outer * r_px)) + 1;
  for (int gy = static_cast<int>(gy0) - reach; gy <= static_cast<int>(gy0) + reach; ++gy)
    for (int gx = static_cast<int>(gx0) - reach; gx <= static_cast<int>(gx0) + reach; ++gx) {
      const double rho = std::hypot(gx - gx0, gy - gy0) / r_px;
      if (rho > o.ring_outer) continue;
      const bool inside = gx >= 0 && gy >= 0 && gx < s.width && gy < s.height;
      const Eigen::Vector3f* pf = inside ? &s.P(gx, gy) : nullptr;
      const bool measured = pf != nullptr && pf->z() != 0.f;
      if (rho >= o.ring_inner) {
        const bool bg = !measured || pf->cast<double>().norm() > range;
        ++ring_n;
        ring_bg += bg;
        if (gy < gy0) ++top_n, top_bg += bg;
        continue;
      }
      if (rho > 1.0) continue;
      if (!measured) {
        ++unmeasured;
        continue;
      }
      const Eigen::Vector3d p = pf->cast<double>();
      const Eigen::Vector3d ray = p.normalized();
      const double b = ray.dot(c->centre);
      const double disc = b * b - c->centre.squaredNorm() + c->radius * c->radius;
      const double t_front = disc >= 0 ? b - std::sqrt(disc) : b;  // the rim: nearest approach
      const double t = p.norm();
      if (t < t_front - o.inlier_tolerance_m) {
        ++front;
      } else if (t > t_front + o.inlier_tolerance_m) {
        ++behind;
      } else {
        const size_t i = static_cast<size_t>(gy) * s.width + gx;
        const Eigen::Vector3d out = (p - c->centre).normalized();
        const Eigen::Vector3d n = s.normals[i].cast<double>();
        // A point without a normal (a noisy or edge window) counts by distance alone.
        if (n.squaredNorm() == 0 || n.dot(out) >= cos_max) {
          ++on;
          covered += s.area[i] > 0 ? s.area[i]
                                   : s.step * s.step * t * t / (dc.fx * dc.fy);
        } else {
          ++behind;
        }
      }
    }
  const int64_t measured = on + front + behind, total = measured + unmeasured;
  c->coverage = measured > 0 ? static_cast<double>(on) / measured : 0;
  c->front_share = measured > 0 ? static_cast<double>(front) / measured : 0;
  c->valid_share = total > 0 ? static_cast<double>(measured) / total : 0;
  c->ring_background = ring_n > 0 ? static_cast<double>(ring_bg) / ring_n : 0;
  c->top_background = top_n > 0 ? static_cast<double>(top_bg) / top_n : 0;
  c->image_y = q.y();
  c->covered_area = covered;
  if (total < 20) {
    c->failure = "its disc is under 20 depth pixels";
  } else if (c->valid_share < o.min_valid_share) {
    c->failure = StrCat("measured share of its disc ", c->valid_share, " < ", o.min_valid_share);
  } else if (c->coverage < o.min_coverage) {
    c->failure = StrCat("coverage ", c->coverage, " < ", o.min_coverage);
  } else if (c->front_share > o.max_front_share) {
    c->failure = StrCat("share in front ", c->front_share, " > ", o.max_front_share);
  } else if (c->ring_background < o.min_ring_background) {
    c->failure = StrCat("ring background ", c->ring_background, " < ", o.min_ring_background);
  } else if (c->top_background < o.min_top_background) {
    c->failure = StrCat("background above ", c->top_background, " < ", o.min_top_background);
  } else {
    c->passed = true;
  }
}

}  // namespace

void HeadLocatorOptions::Check() const {
  CheckRange("head.min_depth_m", min_depth_m, 0.05, 20.0);
  CheckRange("head.max_depth_m", max_depth_m, min_depth_m, 50.0);
  CheckRange("head.min_radius_m", min_radius_m, 0.01, 1.0);
  CheckRange("head.max_radius_m", max_radius_m, min_radius_m, 1.0);
  CheckRange("head.radius_step_m", radius_step_m, 0.001, 1.0);
  HAIRLAB_CHECK((max_radius_m - min_radius_m) / radius_step_m < 200,
                "head.radius_step_m: at most 200 radii between head.min_radius_m and "
                "head.max_radius_m, got ",
                (max_radius_m - min_radius_m) / radius_step_m);
  CheckRange("head.normal_radius_px", normal_radius_px, 1, 30);
  CheckRange("head.max_depth_jump_m", max_depth_jump_m, 0.001, 1.0);
  CheckRange("head.max_surface_variation", max_surface_variation, 0.0, 1.0 / 3.0);
  CheckRange("head.vote_voxel_m", vote_voxel_m, 0.002, 0.2);
  CheckRange("head.max_candidates", max_candidates, 1, 1000);
  CheckRange("head.inlier_tolerance_m", inlier_tolerance_m, 0.001, 0.2);
  CheckRange("head.max_normal_angle_deg", max_normal_angle_deg, 0.0, 90.0);
  CheckRange("head.min_coverage", min_coverage, 0.0, 1.0);
  CheckRange("head.min_valid_share", min_valid_share, 0.0, 1.0);
  CheckRange("head.max_front_share", max_front_share, 0.0, 1.0);
  CheckRange("head.ring_inner", ring_inner, 1.0, 10.0);
  CheckRange("head.ring_outer", ring_outer, ring_inner, 10.0);
  CheckRange("head.min_ring_background", min_ring_background, 0.0, 1.0);
  CheckRange("head.min_top_background", min_top_background, 0.0, 1.0);
  CheckRange("head.min_score_share", min_score_share, 0.0, 1.0);
  CheckRange("head.region_radius", region_radius, 1.0, 20.0);
  CheckRange("head.region_down", region_down, 0.0, 20.0);
  CheckRange("head.agree_m", agree_m, 0.0, 1.0);
}

void PlaceHeadInColor(const Sensor& sensor, const HeadLocatorOptions& o, HeadLocation* head) {
  const CameraModel& cc = sensor.color_camera;
  head->disc = cv::Mat::zeros(cc.height, cc.width, CV_8U);
  head->region = cv::Mat::zeros(cc.height, cc.width, CV_8U);
  const Eigen::Vector3d c = sensor.color_from_depth * head->centre_depth;
  if (c.z() <= 0) return;
  head->centre_color_px = cc.Project(c);
  head->radius_color_px = head->radius_m * cc.fx / c.z();
  const double r = head->radius_color_px;
  const cv::Point centre(static_cast<int>(std::lround(head->centre_color_px.x())),
                         static_cast<int>(std::lround(head->centre_color_px.y())));
  cv::circle(head->disc, centre, static_cast<int>(std::lround(r)), 255, cv::FILLED);
  const int rr = static_cast<int>(std::lround(o.region_radius * r));
  const cv::Point below = centre + cv::Point(0, static_cast<int>(std::lround(o.region_down * r)));
  cv::circle(head->region, centre, rr, 255, cv::FILLED);
  cv::circle(head->region, below, rr, 255, cv::FILLED);
  cv::rectangle(head->region, cv::Point(centre.x - rr, centre.y), cv::Point(below.x + rr, below.y),
                255, cv::FILLED);
}

void AgreeOnHead(const std::vector<Sensor>& sensors, const HeadLocatorOptions& o,
                 std::vector<HeadLocation>* heads, std::vector<HeadSummary*> summaries) {
  HAIRLAB_CHECK(heads->size() == sensors.size(), "head: one head per sensor expected, got ",
                heads->size(), " for ", sensors.size());
  if (!o.enabled || !o.multi_view) return;
  const size_t n = sensors.size();
  std::vector<Eigen::Vector3d> world(n);
  for (size_t i = 0; i < n; ++i)
    if ((*heads)[i].found) world[i] = sensors[i].world_from_depth * (*heads)[i].centre_depth;
  // The largest group of views agreeing with one of them (the first such in
  // sensor order on a tie).
  std::vector<size_t> group;
  for (size_t i = 0; i < n; ++i) {
    if (!(*heads)[i].found) continue;
    std::vector<size_t> g;
    for (size_t j = 0; j < n; ++j)
      if ((*heads)[j].found && (world[j] - world[i]).norm() < o.agree_m) g.push_back(j);
    if (g.size() > group.size()) group = g;
  }
  if (group.size() < 2) return;
  Eigen::Vector3d centre(0, 0, 0);
  double radius = 0;
  for (size_t j : group) centre += world[j], radius += (*heads)[j].radius_m;
  centre /= static_cast<double>(group.size());
  radius /= static_cast<double>(group.size());
  for (size_t i = 0; i < n; ++i) {
    HeadLocation& h = (*heads)[i];
    if (h.found && (world[i] - centre).norm() < o.agree_m) continue;
    const std::string own = h.reason;
    h = HeadLocation();
    h.found = true;
    h.centre_depth = sensors[i].world_from_depth.Inverse() * centre;
    h.radius_m = radius;
    h.reason = StrCat("head of radius ", radius, " m at ", h.centre_depth.norm(), " m, where ",
                      group.size(), " other views agree (own: ", own, ")");
    PlaceHeadInColor(sensors[i], o, &h);
    if (i < summaries.size() && summaries[i] != nullptr) {
      summaries[i]->found = 1;
      summaries[i]->from_views = 1;
      summaries[i]->radius_m = radius;
      summaries[i]->range_m = h.centre_depth.norm();
    }
  }
}

HeadLocation LocateHead(const Sensor& sensor, const SensorFrames& frames, const HeadLocatorOptions& o,
                      HeadSummary* summary) {
  o.Check();
  HeadSummary local;
  HeadSummary* sum = summary ? summary : &local;
  sum->enabled = o.enabled;
  StageTimer timer(sum);
  HeadLocation head;
  if (!o.enabled) {
    head.reason = "head localisation off";
    return head;
  }
  const CameraModel& dc = sensor.depth_camera;
  HAIRLAB_CHECK(frames.depth_mm.type() == CV_16UC1 && frames.depth_mm.cols == dc.width &&
                    frames.depth_mm.rows == dc.height,
                "head: sensor '", sensor.name, "': depth must be CV_16UC1 ", dc.width, "x",
                dc.height);
  const DepthSurface s = MeasureSurface(sensor, frames.depth_mm, o);
  if (s.valid == 0) {
    head.reason = StrCat("no depth between ", o.min_depth_m, " and ", o.max_depth_m, " m");
    return head;
  }
  std::vector<double> radii;
  for (double r = o.min_radius_m; r <= o.max_radius_m + 1e-9; r += o.radius_step_m)
    radii.push_back(r);
  std::vector<Candidate> cands = VotePeaks(s, o, radii);
  sum->candidates = static_cast<int>(cands.size());
  if (cands.empty()) {
    head.reason = "no curved surface of head size in range";
    return head;
  }
  // Score: the area on the sphere, times the background above it squared
  // (a shoulder is as round as a head, but the head and neck sit on it).
  auto score = [](const Candidate& c) { return c.covered_area * c.top_background * c.top_background; };
  const Candidate* strongest = nullptr;
  const Candidate* best_rejected = nullptr;
  for (Candidate& c : cands) {
    RefineSphere(s, o, &c);
    CheckCandidate(sensor, s, o, &c);
    LogDebug("head: sensor '", sensor.name, "': candidate r=", c.radius, " range=", c.centre.norm(),
             " y_px=", c.image_y, " votes=", c.votes, " coverage=", c.coverage, " valid=", c.valid_share,
             " front=", c.front_share, " ring=", c.ring_background, " top=", c.top_background,
             " area=", c.covered_area, c.passed ? " passed" : " failed: " + c.failure);
    if (c.passed && (strongest == nullptr || score(c) > score(*strongest))) strongest = &c;
    if (!c.passed && (best_rejected == nullptr || c.coverage > best_rejected->coverage))
      best_rejected = &c;
  }
  // The head is the highest (image up) of the candidates that score within
  // min_score_share of the strongest: the body is below it.
  const Candidate* best = strongest;
  for (const Candidate& c : cands)
    if (c.passed && score(c) >= o.min_score_share * score(*strongest) && c.image_y < best->image_y)
      best = &c;
  const Candidate& shown = best != nullptr ? *best : *best_rejected;
  sum->coverage = shown.coverage;
  sum->valid_share = shown.valid_share;
  sum->ring_background = shown.ring_background;
  head.coverage = shown.coverage;
  if (best == nullptr) {
    head.reason = StrCat("no head in view: of ", cands.size(),
                         " candidate spheres the best (radius ", shown.radius, " m at ",
                         shown.centre.norm(), " m) fails: ", shown.failure);
    return head;
  }
  head.found = true;
  head.centre_depth = best->centre;
  head.radius_m = best->radius;
  head.reason = StrCat("head of radius ", best->radius, " m at ", best->centre.norm(),
                       " m, coverage ", best->coverage);
  sum->found = 1;
  sum->radius_m = best->radius;
  sum->range_m = best->centre.norm();
  PlaceHeadInColor(sensor, o, &head);
  return head;
}

}  // namespace hairlab
