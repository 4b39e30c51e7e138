#include "recon/trace.h"

#include <array>
#include <cmath>

#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc.hpp>

#include "core/error.h"

namespace hairlab {
namespace {

// The 8 neighbours in cyclic order (N, NE, E, SE, S, SW, W, NW); 4-neighbours
// have even index.
constexpr std::array<int, 8> kDx = {0, 1, 1, 1, 0, -1, -1, -1};
constexpr std::array<int, 8> kDy = {-1, -1, 0, 1, 1, 1, 0, -1};

inline uchar At(const cv::Mat& m, int x, int y) {
  if (x < 0 || y < 0 || x >= m.cols || y >= m.rows) return 0;
  return m.at<uchar>(y, x);
}

int NeighbourCount(const cv::Mat& b, int x, int y) {
  int n = 0;
  for (int k = 0; k < 8; ++k) n += At(b, x + kDx[k], y + kDy[k]) != 0;
  return n;
}

}  // namespace

void TraceOptions::Check() const {
  if (thinning != "zhang_suen" && thinning != "guo_hall")
    Fail("thinning must be \"zhang_suen\" or \"guo_hall\", got \"", thinning, "\"");
  CheckRange("mask_erode_px", mask_erode_px, 0, 100);
  CheckRange("junction_clear_radius_px", junction_clear_radius_px, 0, 10);
  CheckRange("min_length_px", min_length_px, 0.0, 10000.0);
}

int CrossingNumber(const cv::Mat& b, int x, int y) {
  int changes = 0;
  for (int k = 0; k < 8; ++k) {
    const bool a = At(b, x + kDx[k], y + kDy[k]) != 0;
    const bool c = At(b, x + kDx[(k + 1) % 8], y + kDy[(k + 1) % 8]) != 0;
    changes += a != c;
  }
  return changes / 2;
}

TraceResult TraceRidges(const cv::Mat& ridges, const cv::Mat& mask, const TraceOptions& options,
                        StageSummary* summary) {
  options.Check();
  StageSummary local;
  StageSummary* sum = summary ? summary : &local;
  sum->name = "trace";
  StageTimer timer(sum);
  HAIRLAB_CHECK(!ridges.empty() && ridges.type() == CV_8UC1, "trace: ridges must be CV_8UC1");
  HAIRLAB_CHECK(mask.empty() || (mask.type() == CV_8UC1 && mask.size() == ridges.size()),
                "trace: mask must be CV_8UC1 of the ridge image size");
  TraceResult res;
  cv::Mat bin = ridges > 0;
  cv::Mat skel = cv::Mat::zeros(bin.size(), CV_8U);
  // Thin only the ridges' bounding box (thinning sweeps the whole image per pass).
  std::vector<cv::Point> on;
  cv::findNonZero(bin, on);
  if (!on.empty()) {
    cv::Rect box = cv::boundingRect(on);
    box.x -= 2;
    box.y -= 2;
    box.width += 4;
    box.height += 4;
    box &= cv::Rect(0, 0, bin.cols, bin.rows);
    cv::Mat thin;
    cv::ximgproc::thinning(bin(box), thin,
                           options.thinning == "guo_hall" ? cv::ximgproc::THINNING_GUOHALL
                                                          : cv::ximgproc::THINNING_ZHANGSUEN);
    thin.copyTo(skel(box));
  }
  if (!mask.empty()) {
    cv::Mat m = mask > 0;
    if (options.mask_erode_px > 0) {
      const int r = options.mask_erode_px;
      cv::erode(m, m, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * r + 1, 2 * r + 1}));
    }
    skel &= m;
  }
  res.skeleton = skel.clone();

  // Junctions (CN >= 3) found on the unmodified skeleton, then cleared.
  std::vector<cv::Point> pts;
  cv::findNonZero(skel, pts);
  std::vector<cv::Point> junctions;
  for (const auto& p : pts)
    if (CrossingNumber(skel, p.x, p.y) >= 3) junctions.push_back(p);
  const int jr = options.junction_clear_radius_px;
  for (const auto& p : junctions) {
    const cv::Rect r = cv::Rect(p.x - jr, p.y - jr, 2 * jr + 1, 2 * jr + 1) &
                       cv::Rect(0, 0, skel.cols, skel.rows);
    skel(r).setTo(0);
  }
  res.junctions = static_cast<int>(junctions.size());
  // Isolated pixels.
  cv::findNonZero(skel, pts);
  for (const auto& p : pts)
    if (NeighbourCount(skel, p.x, p.y) == 0) {
      skel.at<uchar>(p.y, p.x) = 0;
      ++res.isolated;
    }

  // Trace: from every end (at most one neighbour, or CN 1) first, then loops.
  cv::Mat visited = cv::Mat::zeros(skel.size(), CV_8U);
  cv::findNonZero(skel, pts);
  auto walk = [&](cv::Point start) {
    std::vector<Eigen::Vector2f> line;
    cv::Point p = start;
    visited.at<uchar>(p.y, p.x) = 1;
    line.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y));
    for (;;) {
      int next = -1;
      for (int pass = 0; pass < 2 && next < 0; ++pass) {
        for (int k = pass; k < 8; k += 2) {  // 4-neighbours first, then diagonals
          const int x = p.x + kDx[k], y = p.y + kDy[k];
          if (At(skel, x, y) && !At(visited, x, y)) {
            next = k;
            break;
          }
        }
      }
      if (next < 0) break;
      p = {p.x + kDx[next], p.y + kDy[next]};
      visited.at<uchar>(p.y, p.x) = 1;
      line.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y));
    }
    return line;
  };
  auto length = [](const std::vector<Eigen::Vector2f>& l) {
    double s = 0;
    for (size_t i = 1; i < l.size(); ++i) s += (l[i] - l[i - 1]).norm();
    return s;
  };
  auto keep = [&](std::vector<Eigen::Vector2f> line) {
    if (line.size() < 2 || length(line) < options.min_length_px) {
      ++res.dropped_short;
      return;
    }
    res.polylines.push_back(std::move(line));
  };
  for (const auto& p : pts) {
    if (visited.at<uchar>(p.y, p.x)) continue;
    if (NeighbourCount(skel, p.x, p.y) <= 1 || CrossingNumber(skel, p.x, p.y) == 1) keep(walk(p));
  }
  for (const auto& p : pts)
    if (!visited.at<uchar>(p.y, p.x)) keep(walk(p));

  sum->Count("skeleton_pixels", cv::countNonZero(res.skeleton));
  sum->Count("junctions", res.junctions);
  sum->Count("isolated", res.isolated);
  sum->Count("polylines", static_cast<double>(res.polylines.size()));
  sum->Count("dropped_short", res.dropped_short);
  return res;
}

}  // namespace hairlab
