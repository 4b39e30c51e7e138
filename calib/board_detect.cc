#include "calib/board_detect.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/options.h"

namespace hairlab {

std::vector<Eigen::Vector3d> BoardSpec::ObjectPoints() const {
  std::vector<Eigen::Vector3d> points;
  points.reserve(NumCorners());
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) points.emplace_back(c * square_m, r * square_m, 0.0);
  return points;
}

std::string BoardSpec::Name() const { return StrCat(cols, "x", rows, "x", square_m); }

void BoardSpec::Check() const {
  HAIRLAB_CHECK(cols >= 2 && rows >= 2, "board: at least 2x2 inner corners expected, got ", cols,
                "x", rows);
  HAIRLAB_CHECK(cols <= 100 && rows <= 100, "board: at most 100x100 inner corners, got ", cols, "x",
                rows);
  HAIRLAB_CHECK(std::isfinite(square_m) && square_m > 1e-4 && square_m < 1.0,
                "board: square size must be in (0.0001, 1) metres, got ", square_m);
}

BoardSpec ParseBoardSpec(const std::string& text) {
  std::string s = text;
  // iai_kinect2 names boards "chess5x7x0.03" (and "circle..." for grids we do not support).
  if (s.rfind("chess", 0) == 0) s = s.substr(5);
  auto fail = [&]() {
    Fail("board '", text,
         "': expected <inner corners per row>x<inner corners per column>x<square metres>, "
         "e.g. 5x7x0.030 (iai_kinect2's chess5x7x0.03)");
  };
  const size_t x1 = s.find('x');
  if (x1 == std::string::npos) fail();
  const size_t x2 = s.find('x', x1 + 1);
  if (x2 == std::string::npos) fail();
  auto parse_int = [&](const std::string& part) {
    if (part.empty() || part.size() > 4) fail();
    for (char ch : part)
      if (ch < '0' || ch > '9') fail();
    return std::atoi(part.c_str());
  };
  BoardSpec board;
  board.cols = parse_int(s.substr(0, x1));
  board.rows = parse_int(s.substr(x1 + 1, x2 - x1 - 1));
  const std::string size = s.substr(x2 + 1);
  if (size.empty()) fail();
  char* end = nullptr;
  board.square_m = std::strtod(size.c_str(), &end);
  if (end == nullptr || *end != '\0') fail();
  try {
    board.Check();
  } catch (const Error& e) {
    Fail("board '", text, "': ", e.what());
  }
  return board;
}

void IrToneMapOptions::Check() const {
  HAIRLAB_CHECK(mapping == "log" || mapping == "gamma" || mapping == "linear",
                "mapping must be log, gamma or linear, got '", mapping, "'");
  CheckRange("gamma", gamma, 0.05, 5.0);
  CheckRange("low_percentile", low_percentile, 0.0, 50.0);
  CheckRange("high_percentile", high_percentile, 50.0, 100.0);
  HAIRLAB_CHECK(low_percentile < high_percentile,
                "low_percentile must be below high_percentile, got ", low_percentile,
                " >= ", high_percentile);
  CheckRange("clahe_clip_limit", clahe_clip_limit, 0.1, 100.0);
  CheckRange("clahe_tiles", clahe_tiles, 1, 64);
}

void BoardDetectOptions::Check() const {
  CheckRange("max_grid_rms_px", max_grid_rms_px, 0.01, 100.0);
  CheckRange("ir_upscale", ir_upscale, 1, 4);
  HAIRLAB_CHECK(
      color_search_width == 0 || (color_search_width >= 320 && color_search_width <= 8192),
      "color_search_width must be 0 or in [320, 8192], got ", color_search_width);
  CheckRange("subpix_half_window", subpix_half_window, 1, 30);
  HAIRLAB_CHECK(ir_retry_mapping.empty() || ir_retry_mapping == "log" ||
                    ir_retry_mapping == "gamma" || ir_retry_mapping == "linear",
                "ir_retry_mapping must be empty, log, gamma or linear, got '", ir_retry_mapping,
                "'");
  HAIRLAB_CHECK(ir_refine == "subpix" || ir_refine == "sb", "ir_refine must be subpix or sb, got '",
                ir_refine, "'");
  HAIRLAB_CHECK(color_refine == "subpix" || color_refine == "sb",
                "color_refine must be subpix or sb, got '", color_refine, "'");
  CheckOptions(ir);
}

cv::Mat ToneMapIr(const cv::Mat& ir, const IrToneMapOptions& options) {
  HAIRLAB_CHECK(!ir.empty() && ir.type() == CV_16UC1,
                "ToneMapIr: expected a CV_16UC1 IR image, got ",
                ir.empty() ? std::string("an empty image") : StrCat("type ", ir.type()));
  // Histogram of the valid pixels (0 = no return / invalid).
  std::vector<int64_t> hist(65536, 0);
  int64_t valid = 0;
  for (int y = 0; y < ir.rows; ++y) {
    const uint16_t* row = ir.ptr<uint16_t>(y);
    for (int x = 0; x < ir.cols; ++x) {
      if (row[x] != 0) {
        ++hist[row[x]];
        ++valid;
      }
    }
  }
  cv::Mat out(ir.size(), CV_8UC1, cv::Scalar(0));
  if (valid == 0) return out;
  auto percentile_value = [&](double p) {
    const int64_t target = static_cast<int64_t>(std::floor(p / 100.0 * (valid - 1)));
    int64_t seen = 0;
    for (int v = 1; v < 65536; ++v) {
      seen += hist[v];
      if (seen > target) return v;
    }
    return 65535;
  };
  const int lo = percentile_value(options.low_percentile);
  const int hi = std::max(lo + 1, percentile_value(options.high_percentile));
  auto f = [&](double a) {
    if (options.mapping == "log") return std::log1p(a);
    if (options.mapping == "gamma") return std::pow(a, options.gamma);
    return a;
  };
  const double f_lo = f(lo), f_hi = f(hi);
  std::vector<uint8_t> lut(65536);
  lut[0] = 0;
  for (int v = 1; v < 65536; ++v) {
    const double t = (f(v) - f_lo) / (f_hi - f_lo);
    lut[v] = static_cast<uint8_t>(std::clamp(std::lround(255.0 * t), 0l, 255l));
  }
  for (int y = 0; y < ir.rows; ++y) {
    const uint16_t* in = ir.ptr<uint16_t>(y);
    uint8_t* o = out.ptr<uint8_t>(y);
    for (int x = 0; x < ir.cols; ++x) o[x] = lut[in[x]];
  }
  if (options.clahe) {
    cv::Ptr<cv::CLAHE> clahe = cv::createCLAHE(options.clahe_clip_limit,
                                               cv::Size(options.clahe_tiles, options.clahe_tiles));
    cv::Mat equalised;
    clahe->apply(out, equalised);
    out = equalised;
  }
  return out;
}

namespace {

// Smallest distance between neighbouring corners (rows of `cols`).
double MinCornerSpacing(const std::vector<cv::Point2f>& pts, int cols, int rows) {
  double best = std::numeric_limits<double>::infinity();
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const cv::Point2f p = pts[r * cols + c];
      if (c + 1 < cols) best = std::min(best, cv::norm(pts[r * cols + c + 1] - p));
      if (r + 1 < rows) best = std::min(best, cv::norm(pts[(r + 1) * cols + c] - p));
    }
  }
  return best;
}

void RefineCorners(const cv::Mat& gray, const BoardSpec& board, int max_half_window,
                   std::vector<cv::Point2f>* pts) {
  // The window must stay inside the corner's own four squares.
  const double spacing = MinCornerSpacing(*pts, board.cols, board.rows);
  const int half =
      std::max(2, std::min(max_half_window, static_cast<int>(std::floor(0.4 * spacing))));
  cv::cornerSubPix(gray, *pts, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
}

struct Found {
  bool found = false;
  std::vector<cv::Point2f> pts;
  std::string detector;
};

Found FindClassic(const cv::Mat& gray, const BoardSpec& board) {
  std::vector<cv::Point2f> pts;
  // No CALIB_CB_NORMALIZE_IMAGE: its global histogram equalisation washes out
  // a small board in a large dark (IR) or bright surround; the adaptive
  // threshold copes with uneven light by itself.
  // CALIB_CB_FAST_CHECK: an image without a board (a sensor behind it) is
  // rejected in milliseconds instead of seconds.
  const int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_FAST_CHECK;
  if (cv::findChessboardCorners(gray, cv::Size(board.cols, board.rows), pts, flags) &&
      static_cast<int>(pts.size()) == board.NumCorners())
    return {true, std::move(pts), "classic"};
  return {};
}

Found FindSectorBased(const cv::Mat& gray, const BoardSpec& board) {
  std::vector<cv::Point2f> pts;
  const int flags = cv::CALIB_CB_ACCURACY;
  if (cv::findChessboardCornersSB(gray, cv::Size(board.cols, board.rows), pts, flags) &&
      static_cast<int>(pts.size()) == board.NumCorners())
    return {true, std::move(pts), "sb"};
  return {};
}

// Mean distance between neighbouring corners (rows of `cols`).
double MeanCornerSpacing(const std::vector<cv::Point2f>& pts, int cols, int rows) {
  double sum = 0;
  int n = 0;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const cv::Point2f p = pts[r * cols + c];
      if (c + 1 < cols) sum += cv::norm(pts[r * cols + c + 1] - p), ++n;
      if (r + 1 < rows) sum += cv::norm(pts[(r + 1) * cols + c] - p), ++n;
    }
  }
  return n > 0 ? sum / n : 0.0;
}

// The sector-based detector in a crop of `gray` around corners found
// elsewhere (in `gray`'s pixels): its accuracy at a fraction of the cost of a
// whole-image search. The crop holds the outer squares and the white border
// (two corner spacings beyond the outer corners). Not found when it fails.
Found FindSectorBasedAround(const cv::Mat& gray, const BoardSpec& board,
                            const std::vector<cv::Point2f>& around) {
  cv::Rect box = cv::boundingRect(around);
  const int pad = static_cast<int>(2.0 * MeanCornerSpacing(around, board.cols, board.rows)) + 8;
  box = cv::Rect(box.x - pad, box.y - pad, box.width + 2 * pad, box.height + 2 * pad) &
        cv::Rect(0, 0, gray.cols, gray.rows);
  if (box.width < 16 || box.height < 16) return {};
  Found f = FindSectorBased(gray(box), board);
  for (auto& p : f.pts) p += cv::Point2f(static_cast<float>(box.x), static_cast<float>(box.y));
  return f;
}

// Refinement of corners found by the classic detector (`refine`: "subpix" or
// "sb", BoardDetectOptions); "sb" falls back to cornerSubPix when the
// sector-based detector does not find the board in the crop.
void RefineClassic(const cv::Mat& gray, const BoardSpec& board, const std::string& refine,
                   int max_half_window, Found* f) {
  if (refine == "sb") {
    Found sb = FindSectorBasedAround(gray, board, f->pts);
    if (sb.found) {
      f->pts = std::move(sb.pts);
      f->detector = "classic+sb";
      return;
    }
  }
  RefineCorners(gray, board, max_half_window, &f->pts);
}

cv::Mat ToGray8(const cv::Mat& image) {
  HAIRLAB_CHECK(
      !image.empty() && image.depth() == CV_8U && (image.channels() == 1 || image.channels() == 3),
      "DetectBoard: expected an 8-bit grey or BGR image, got ",
      image.empty() ? std::string("an empty image")
                    : StrCat("depth ", image.depth(), " with ", image.channels(), " channels"));
  if (image.channels() == 1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  return gray;
}

// Pixel-centre convention (core/camera.h): a pixel x of an image scaled by s
// (new = s * old in size) sits at (x + 0.5) * s - 0.5.
cv::Point2f Rescale(const cv::Point2f& p, double s) {
  return {static_cast<float>((p.x + 0.5) * s - 0.5), static_cast<float>((p.y + 0.5) * s - 0.5)};
}

// Corners of the searched image in the output image's pixels (scale s),
// canonical order and grid check; not found when outside the image.
BoardDetection Finish(const Found& f, const BoardSpec& board, const BoardDetectOptions& options,
                      const cv::Size& size, double scale_to_image) {
  BoardDetection d;
  if (!f.found) return d;
  d.corners.reserve(f.pts.size());
  for (const auto& p : f.pts) {
    const cv::Point2f q = Rescale(p, scale_to_image);
    if (!std::isfinite(q.x) || !std::isfinite(q.y) || q.x < -0.5 || q.y < -0.5 ||
        q.x > size.width - 0.5 || q.y > size.height - 0.5)
      return BoardDetection();
    d.corners.emplace_back(q.x, q.y);
  }
  CanonicalizeCornerOrder(board, options.mirrored, &d.corners);
  d.grid_rms_px = BoardGridRms(board, d.corners);
  d.found = true;
  d.detector = f.detector;
  return d;
}

// Runs the detectors in the options' order until one passes the grid check;
// `classic` and `sector_based` run one detector each and give the corners in
// the output image's pixels. A detection that fails the check is kept only
// when nothing better is found, and then reported as not found.
template <class Classic, class SectorBased>
BoardDetection RunDetectors(const BoardDetectOptions& options, Classic classic,
                            SectorBased sector_based) {
  BoardDetection best;
  best.grid_rms_px = std::numeric_limits<double>::infinity();
  for (int k = 0; k < (options.fallback ? 2 : 1); ++k) {
    const bool sb = (k == 0) == options.sector_based_first;
    // A board the classic detector found but that failed the grid check (a
    // blurred one) needs no quick check.
    BoardDetection d = sb ? sector_based(!std::isfinite(best.grid_rms_px)) : classic();
    if (!d.found) continue;
    if (d.grid_rms_px <= options.max_grid_rms_px) return d;
    if (d.grid_rms_px < best.grid_rms_px) best = std::move(d);
  }
  const double rms = best.grid_rms_px;
  BoardDetection none;
  none.grid_rms_px = std::isfinite(rms) ? rms : 0.0;
  none.detector = best.detector;
  return none;
}

// False when the options ask for the quick check and it sees no board.
bool QuickCheck(const cv::Mat& gray, const BoardSpec& board, const BoardDetectOptions& options) {
  return !options.sb_quick_check || cv::checkChessboard(gray, cv::Size(board.cols, board.rows));
}

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

BoardDetection DetectBoard(const cv::Mat& image, const BoardSpec& board,
                           const BoardDetectOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  board.Check();
  const cv::Mat gray = ToGray8(image);
  auto classic = [&]() {
    if (options.color_search_width > 0 && gray.cols > options.color_search_width) {
      // Search small, refine at full size.
      const double s = static_cast<double>(options.color_search_width) / gray.cols;
      cv::Mat small;
      cv::resize(gray, small, cv::Size(), s, s, cv::INTER_AREA);
      Found f = FindClassic(small, board);
      if (f.found) {
        for (auto& p : f.pts) p = Rescale(p, static_cast<double>(gray.cols) / small.cols);
        RefineClassic(gray, board, options.color_refine, options.subpix_half_window, &f);
        return Finish(f, board, options, gray.size(), 1.0);
      }
      // A board that is small in the image may vanish at reduced size.
    }
    Found f = FindClassic(gray, board);
    if (f.found) RefineClassic(gray, board, options.color_refine, options.subpix_half_window, &f);
    return Finish(f, board, options, gray.size(), 1.0);
  };
  auto sector_based = [&](bool check) {
    if (options.color_search_width <= 0 || gray.cols <= options.color_search_width) {
      if (check && !QuickCheck(gray, board, options)) return BoardDetection();
      return Finish(FindSectorBased(gray, board), board, options, gray.size(), 1.0);
    }
    // Find at reduced size, then again at full size in a crop around the board
    // (full-size accuracy at a fraction of the full-size search).
    const double s = static_cast<double>(options.color_search_width) / gray.cols;
    cv::Mat small;
    cv::resize(gray, small, cv::Size(), s, s, cv::INTER_AREA);
    if (check && !QuickCheck(small, board, options)) return BoardDetection();
    Found f = FindSectorBased(small, board);
    if (!f.found) return BoardDetection();
    for (auto& p : f.pts) p = Rescale(p, static_cast<double>(gray.cols) / small.cols);
    cv::Rect box = cv::boundingRect(f.pts);
    const int pad = static_cast<int>(2.0 * MinCornerSpacing(f.pts, board.cols, board.rows)) + 8;
    box = cv::Rect(box.x - pad, box.y - pad, box.width + 2 * pad, box.height + 2 * pad) &
          cv::Rect(0, 0, gray.cols, gray.rows);
    Found fine = FindSectorBased(gray(box), board);
    if (fine.found) {
      for (auto& p : fine.pts)
        p += cv::Point2f(static_cast<float>(box.x), static_cast<float>(box.y));
      f = fine;
    }
    return Finish(f, board, options, gray.size(), 1.0);
  };
  BoardDetection d = RunDetectors(options, classic, sector_based);
  d.seconds = SecondsSince(t0);
  return d;
}

BoardDetection DetectBoardIr(const cv::Mat& ir, const BoardSpec& board,
                             const BoardDetectOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  board.Check();
  auto upscaled = [&](const IrToneMapOptions& tone) {
    const cv::Mat mapped = ToneMapIr(ir, tone);
    if (options.ir_upscale <= 1) return mapped;
    cv::Mat search;
    cv::resize(mapped, search, cv::Size(), options.ir_upscale, options.ir_upscale, cv::INTER_CUBIC);
    return search;
  };
  const cv::Mat search = upscaled(options.ir);
  const cv::Size size = ir.size();
  const double back = 1.0 / options.ir_upscale;
  auto classic = [&]() {
    Found f = FindClassic(search, board);
    if (f.found) {
      RefineClassic(search, board, options.ir_refine, options.subpix_half_window, &f);
    } else if (!options.ir_retry_mapping.empty() &&
               options.ir_retry_mapping != options.ir.mapping) {
      IrToneMapOptions retry = options.ir;
      retry.mapping = options.ir_retry_mapping;
      const cv::Mat other = upscaled(retry);
      f = FindClassic(other, board);
      if (f.found) RefineClassic(other, board, options.ir_refine, options.subpix_half_window, &f);
    }
    return Finish(f, board, options, size, back);
  };
  auto sector_based = [&](bool check) {
    if (check && !QuickCheck(search, board, options)) return BoardDetection();
    return Finish(FindSectorBased(search, board), board, options, size, back);
  };
  BoardDetection d = RunDetectors(options, classic, sector_based);
  d.seconds = SecondsSince(t0);
  return d;
}

double BoardGridRms(const BoardSpec& board, const std::vector<Eigen::Vector2d>& corners) {
  HAIRLAB_CHECK(static_cast<int>(corners.size()) == board.NumCorners(), "BoardGridRms: expected ",
                board.NumCorners(), " corners, got ", corners.size());
  std::vector<cv::Point2d> src, dst;
  for (const auto& p : board.ObjectPoints()) src.emplace_back(p.x(), p.y());
  for (const auto& c : corners) dst.emplace_back(c.x(), c.y());
  const cv::Mat h = cv::findHomography(src, dst, 0);
  if (h.empty()) return std::numeric_limits<double>::infinity();
  std::vector<cv::Point2d> mapped;
  cv::perspectiveTransform(src, mapped, h);
  double sum = 0;
  for (size_t i = 0; i < dst.size(); ++i) {
    const cv::Point2d e = mapped[i] - dst[i];
    sum += e.dot(e);
  }
  return std::sqrt(sum / dst.size());
}

namespace {

struct Axes {
  Eigen::Vector2d row_dir;  // board +x in the image
  Eigen::Vector2d col_dir;  // board +y in the image
};

Axes BoardAxes(const BoardSpec& board, const std::vector<Eigen::Vector2d>& c) {
  Axes a{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  for (int r = 0; r < board.rows; ++r)
    a.row_dir += c[r * board.cols + board.cols - 1] - c[r * board.cols];
  for (int k = 0; k < board.cols; ++k) a.col_dir += c[(board.rows - 1) * board.cols + k] - c[k];
  return a;
}

}  // namespace

void CanonicalizeCornerOrder(const BoardSpec& board, bool mirrored,
                             std::vector<Eigen::Vector2d>* corners) {
  HAIRLAB_CHECK(static_cast<int>(corners->size()) == board.NumCorners(),
                "CanonicalizeCornerOrder: expected ", board.NumCorners(), " corners, got ",
                corners->size());
  std::vector<Eigen::Vector2d>& c = *corners;
  const int cols = board.cols, rows = board.rows;
  // Handedness: mirror the labels along the rows when it is wrong.
  {
    const Axes a = BoardAxes(board, c);
    const double cross = a.row_dir.x() * a.col_dir.y() - a.row_dir.y() * a.col_dir.x();
    if ((mirrored ? -cross : cross) < 0) {
      for (int r = 0; r < rows; ++r) std::reverse(c.begin() + r * cols, c.begin() + (r + 1) * cols);
    }
  }
  if (rows != cols) {
    const Axes a = BoardAxes(board, c);
    const bool col_more_vertical = std::abs(a.col_dir.y()) / std::max(a.col_dir.norm(), 1e-12) >=
                                   std::abs(a.row_dir.y()) / std::max(a.row_dir.norm(), 1e-12);
    const double down = col_more_vertical ? a.col_dir.y() : a.row_dir.y();
    if (down < 0) std::reverse(c.begin(), c.end());
    return;
  }
  // Square board: of the four turns, the one whose +y points most downward.
  const int n = cols;
  std::vector<Eigen::Vector2d> best = c, turned = c;
  double best_down = -2;
  for (int k = 0; k < 4; ++k) {
    const Axes a = BoardAxes(board, turned);
    const double down = a.col_dir.y() / std::max(a.col_dir.norm(), 1e-12);
    if (down > best_down) {
      best_down = down;
      best = turned;
    }
    // Turn the labels by 90°: new (r, c) = old (c, n - 1 - r).
    std::vector<Eigen::Vector2d> next(turned.size());
    for (int r = 0; r < n; ++r)
      for (int q = 0; q < n; ++q) next[r * n + q] = turned[q * n + (n - 1 - r)];
    turned = std::move(next);
  }
  c = std::move(best);
}

std::vector<Eigen::Vector2d> TurnCornerOrder180(const std::vector<Eigen::Vector2d>& corners) {
  return std::vector<Eigen::Vector2d>(corners.rbegin(), corners.rend());
}

std::vector<Eigen::Vector2d> ProjectBoard(const CameraModel& camera, const BoardSpec& board,
                                          const Rigid3& camera_from_board) {
  std::vector<Eigen::Vector2d> out;
  for (const auto& p : board.ObjectPoints()) {
    const Eigen::Vector3d q = camera_from_board * p;
    out.push_back(q.z() > 1e-9 ? camera.Project(q)
                               : Eigen::Vector2d(std::numeric_limits<double>::quiet_NaN(),
                                                 std::numeric_limits<double>::quiet_NaN()));
  }
  return out;
}

BoardPose EstimateBoardPose(const CameraModel& camera, const BoardSpec& board,
                            const std::vector<Eigen::Vector2d>& corners) {
  HAIRLAB_CHECK(static_cast<int>(corners.size()) == board.NumCorners(),
                "EstimateBoardPose: expected ", board.NumCorners(), " corners, got ",
                corners.size());
  std::vector<cv::Point3d> object;
  for (const auto& p : board.ObjectPoints()) object.emplace_back(p.x(), p.y(), p.z());
  // IPPE on exactly undistorted points (cv::undistortPoints' fixed iterations
  // are ~0.1 px off in the Kinect IR corners), then LM through the full model.
  std::vector<cv::Point2d> normalized, pixels;
  for (const auto& c : corners) {
    const Eigen::Vector2d d((c.x() - camera.cx) / camera.fx, (c.y() - camera.cy) / camera.fy);
    const Eigen::Vector2d n = camera.Undistort(d);
    normalized.emplace_back(n.x(), n.y());
    pixels.emplace_back(c.x(), c.y());
  }
  cv::Mat rvec, tvec;
  const cv::Matx33d identity = cv::Matx33d::eye();
  HAIRLAB_CHECK(cv::solvePnP(object, normalized, identity, cv::noArray(), rvec, tvec, false,
                             cv::SOLVEPNP_IPPE),
                "EstimateBoardPose: planar PnP failed");
  const std::vector<double> dist = camera.DistCoeffs();
  cv::solvePnPRefineLM(
      object, pixels, camera.K(), dist, rvec, tvec,
      cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-12));
  BoardPose pose;
  const Eigen::Vector3d aa(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
  const Eigen::Vector3d t(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  pose.camera_from_board = Rigid3::FromAxisAngle(aa, t);
  const auto projected = ProjectBoard(camera, board, pose.camera_from_board);
  double sum = 0;
  for (size_t i = 0; i < corners.size(); ++i) {
    const double e = (projected[i] - corners[i]).norm();
    sum += e * e;
    pose.max_px = std::max(pose.max_px, std::isfinite(e) ? e : 1e9);
  }
  pose.rms_px = std::sqrt(sum / corners.size());
  if (!std::isfinite(pose.rms_px)) pose.rms_px = 1e9;
  return pose;
}

}  // namespace hairlab
