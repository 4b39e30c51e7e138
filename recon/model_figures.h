// The paper's figures of the 3D model (BGR images, orthographic splats):
// Figure 6 (the aligned point clouds), Figure 9 (the guides before and after
// 3D connection) and Figure 10 (the full model from three sides).
#pragma once

#include <filesystem>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/hair.h"
#include "core/sensor.h"
#include "recon/point_cloud.h"

namespace hairlab {

// Points seen along `view_dir` with `up` up, one colour (RGB in [0, 1]) each.
cv::Mat RenderPoints(const std::vector<Eigen::Vector3f>& points,
                     const std::vector<Eigen::Vector3f>& colors, const Eigen::Vector3f& view_dir,
                     const Eigen::Vector3f& up, int size);
// Strands as lines (their colours, or grey with red roots and blue tips
// when `mark_ends`).
cv::Mat RenderStrands(const HairModel& hair, const Eigen::Vector3f& view_dir,
                      const Eigen::Vector3f& up, int size, bool mark_ends);

struct ModelFigureInputs {
  const Sensor& reference;                  // the figures look along its depth axis
  const std::vector<SensorCloud>* clouds;   // aligned, world frame
  const HairModel* guides_before;           // merged guides, before 3D connection
  const HairModel* guides;                  // after it
  const HairModel* strands;                 // the full model
  Eigen::Vector3f up{0, 1, 0};              // the rig's up (EstimateUp)
};

// <dir>/fig6_aligned_clouds.png, fig9_guides_connection.png, fig10_model.png,
// side by side.
void WriteModelFigures(const std::filesystem::path& dir, const ModelFigureInputs& inputs);
// The figures one at a time: Figure 6 needs only the aligned clouds (a
// pipeline may write it while the later stages run), Figure 9 the guides,
// Figure 10 the full model.
void WriteFigure6(const std::filesystem::path& dir, const ModelFigureInputs& inputs);
void WriteFigure9(const std::filesystem::path& dir, const ModelFigureInputs& inputs);
void WriteFigure10(const std::filesystem::path& dir, const ModelFigureInputs& inputs);

}  // namespace hairlab
