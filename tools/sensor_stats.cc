// sensor_stats: the sensor-realism statistics (eval/sensor_stats.h) of capture
// folders and of real iai_kinect2 frames, one line per view: invalid share,
// flying share of discontinuity pixels (and, on a second line, per jump size),
// median 9x9 plane sigma per 500 mm bin
// and, with --board, the color image's checkerboard edge rise (and the
// near-frontal views' median over all views given).
//
//   build/tools/sensor_stats CAPTURE...                 (every sensor of each)
//   build/tools/sensor_stats --iai ../shared/data/kinect/iai_alberttjc --frame 0000,0001
//   build/tools/sensor_stats --board 5x7 BOARD_CAPTURE/*  (calibration_board poses)
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/capture.h"
#include "core/error.h"
#include "eval/sensor_stats.h"

namespace hairlab {
namespace {

struct Board {
  int cols = 0, rows = 0;
};

Board ParseBoard(const std::string& text) {
  Board b;
  char x = 0;
  if (std::sscanf(text.c_str(), "%d%c%d", &b.cols, &x, &b.rows) != 3 || x != 'x' || b.cols < 2 ||
      b.rows < 2)
    Fail("--board: expected inner corners as COLSxROWS (e.g. 5x7), got '", text, "'");
  return b;
}

std::vector<EdgeRiseStats> g_rises;
std::vector<std::string> g_rise_names;

void Report(const std::string& name, const cv::Mat& depth, const cv::Mat& color,
            const Board* board) {
  const DepthRealismStats s = MeasureDepthRealism(depth);
  std::printf("%-28s %s", name.c_str(), FormatDepthRealism(s).c_str());
  if (board) {
    const EdgeRiseStats e = MeasureEdgeRise(color, board->cols, board->rows);
    if (e.found)
      std::printf("  edge rise %.2f px (%d edges, square %.1f px)", e.median_rise_px, e.edges,
                  e.square_px);
    else
      std::printf("  edge rise: no board");
    g_rises.push_back(e);
    g_rise_names.push_back(name);
  }
  std::printf("\n%-28s %s\n", "", FormatFlyingByJump(s).c_str());
}

cv::Mat Read(const std::filesystem::path& p) {
  cv::Mat m = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
  if (m.empty()) Fail("cannot read ", p.string());
  return m;
}

void Run(const std::vector<std::string>& captures, const std::string& iai,
         const std::vector<std::string>& frames, const std::string& board_text) {
  Board board;
  const Board* b = nullptr;
  if (!board_text.empty()) {
    board = ParseBoard(board_text);
    b = &board;
  }
  if (!iai.empty())
    for (const auto& f : frames) {
      const std::filesystem::path dir(iai);
      const cv::Mat depth = Read(dir / (f + "_sync_depth.png"));
      if (depth.type() != CV_16UC1)
        Fail((dir / (f + "_sync_depth.png")).string(), ": expected 16-bit depth in mm");
      cv::Mat color = Read(dir / (f + "_sync_color.png"));
      if (color.depth() != CV_8U) Fail((dir / (f + "_sync_color.png")).string(), ": expected 8 bits");
      Report(StrCat(dir.filename().string(), "/", f), depth, color, b);
    }
  for (const auto& c : captures) {
    const CaptureInfo info = ReadCaptureInfo(c);
    for (const Sensor& s : info.sensors) {
      const SensorFrames fr = ReadSensorFrames(c, s);
      Report(StrCat(std::filesystem::path(c).filename().string(), "/", s.name), fr.depth_mm,
             fr.color, b);
    }
  }
  if (b) {
    const std::vector<int> near = NearFrontal(g_rises);
    std::vector<double> r;
    std::string names;
    for (int i : near) {
      r.push_back(g_rises[i].median_rise_px);
      names += " " + g_rise_names[i];
    }
    std::sort(r.begin(), r.end());
    if (r.empty())
      std::printf("near-frontal edge rise: no board found\n");
    else
      std::printf("near-frontal edge rise: median %.2f px over %zu views:%s\n",
                  r.size() % 2 ? r[r.size() / 2] : 0.5 * (r[r.size() / 2 - 1] + r[r.size() / 2]),
                  r.size(), names.c_str());
  }
}

}  // namespace
}  // namespace hairlab

int main(int argc, char** argv) {
  CLI::App app(
      "Sensor-realism statistics (eval/sensor_stats.h) per view: invalid share, flying share of "
      "depth-discontinuity pixels, 9x9 plane sigma per 500 mm bin, and with --board the color "
      "checkerboard's 10-90 % edge rise.");
  std::vector<std::string> captures;
  std::string iai, board;
  std::string frame_list = "0000";
  app.add_option("CAPTURE", captures, "capture folders (every sensor of each)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--iai", iai, "an iai_kinect2 recording folder (NNNN_sync_depth.png, ...)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--frame", frame_list, "frames of --iai, comma-separated NNNN (default 0000)");
  app.add_option("--board", board, "inner corners COLSxROWS: measure the color edge rise");
  CLI11_PARSE(app, argc, argv);
  if (captures.empty() && iai.empty()) {
    std::fprintf(stderr, "error: give capture folders or --iai DIR\n");
    return 2;
  }
  std::vector<std::string> frames;
  for (size_t start = 0; start <= frame_list.size();) {
    const size_t comma = std::min(frame_list.find(',', start), frame_list.size());
    if (comma > start) frames.push_back(frame_list.substr(start, comma - start));
    start = comma + 1;
  }
  try {
    hairlab::Run(captures, iai, frames, board);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
