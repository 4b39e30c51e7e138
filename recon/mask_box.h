// The box of a mask's pixels grown by a margin, clipped to the image: the
// region the 2D stages filter instead of the whole color image (the hair is a
// small part of it).
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace hairlab {

// The bounding box of the nonzero pixels of `mask` (CV_8UC1) grown by
// `margin` px on every side and clipped to the image; an empty rectangle
// when the mask has no pixel.
inline cv::Rect PaddedMaskBox(const cv::Mat& mask, int margin) {
  std::vector<cv::Point> pts;
  cv::findNonZero(mask, pts);
  if (pts.empty()) return {};
  cv::Rect box = cv::boundingRect(pts);
  box.x -= margin;
  box.y -= margin;
  box.width += 2 * margin;
  box.height += 2 * margin;
  return box & cv::Rect(0, 0, mask.cols, mask.rows);
}

}  // namespace hairlab
