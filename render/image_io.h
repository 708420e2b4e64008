// Turning rendered buffers into pictures people look at. All writes are atomic (temp file + rename).
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "render/rasterizer.h"

namespace gradnav {

// rgb [H, W, 3] floats in [0, 1] -> 8-bit BGR image.
cv::Mat rgb_to_mat(const float* rgb, int width, int height);
// depth [H, W] metres -> colour-mapped BGR image (near = yellow, far = purple; 0 = black), range [0, max_depth].
cv::Mat depth_to_mat(const float* depth, int width, int height, float max_depth);
// Image i of a batch: RGB and depth side by side, upscaled (nearest) so the picture is at least
// `min_width` pixels wide per panel.
cv::Mat rgb_depth_panel(const ImageBatch& batch, int i, float max_depth = 8.0f, int min_width = 256);
// Writes a PNG (or any OpenCV-supported extension) atomically; throws gradnav::Error on failure.
void write_image(const std::string& path, const cv::Mat& image);

}  // namespace gradnav
