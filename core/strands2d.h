// 2D strands of one sensor's color image (the paper's Section 4 output), in
// color-pixel coordinates (camera.h convention): `<recon>/<sensor>/strands2d.json`.
// recon writes it, eval scores it, and it lives in core so neither depends on
// the other.
//
//   {"format": "hairlab.strands2d", "version": 1, "sensor": "back",
//    "image_size": [1920, 1080],
//    "segments": [{"id": 0, "polyline": [[x, y], ...], "control_points": [[x, y] x 10]}, ...],
//    "strands":  [{"id": 0, "segments": [3, 0, 7], "polyline": [[x, y], ...]}, ...]}
//
// A segment's control point 0 is its head (root side) and 9 its tail; a
// strand lists the segments grow-and-connect joined, head to tail. Segment ids
// are stable through grow-and-connect, so which segments were joined can be scored.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace hairlab {

inline constexpr int kControlPointsPerSegment = 10;  // 1 head, 8 body, 1 tail (the paper)

struct Segment2D {
  int id = 0;
  std::vector<Eigen::Vector2f> polyline;
  std::array<Eigen::Vector2f, kControlPointsPerSegment> control_points;
};

struct Strand2D {
  int id = 0;
  std::vector<int> segment_ids;  // head to tail
  std::vector<Eigen::Vector2f> polyline;
};

struct Strands2D {
  std::string sensor;
  int image_width = 0;
  int image_height = 0;
  std::vector<Segment2D> segments;
  std::vector<Strand2D> strands;

  // Each pair of consecutive segment ids in a strand is one connection.
  int NumConnections() const;
};

void WriteStrands2D(const std::filesystem::path& path, const Strands2D& strands);
Strands2D ReadStrands2D(const std::filesystem::path& path);

}  // namespace hairlab
