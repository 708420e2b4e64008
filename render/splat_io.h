// Reading and writing splat files.
//  - 3DGS PLY (INRIA layout): binary little-endian or ASCII; properties found by name in any order, extra
//    properties ignored. Required: x y z, f_dc_0..2, opacity, scale_0..2, rot_0..3. Optional: nx ny nz,
//    f_rest_* (3 * ((d+1)^2 - 1) of them for SH degree d, stored channel-major in the file:
//    f_rest[c * (K-1) + (k-1)] for channel c and coefficient k >= 1).
//  - antimatter15 .splat: 32 bytes per splat (3 float32 position, 3 float32 scale (activated), 4 uint8 RGBA,
//    4 uint8 rotation (w, x, y, z) encoded as (q * 128 + 128)).
// Stored values stay pre-activation in GaussianCloud (render/gaussian_cloud.h).
// Bad input throws gradnav::Error naming the file and the problem; nothing crashes or allocates without bound.
// Gaussians with non-finite values are dropped; the count is reported through `SplatReadReport` and a warning
// on stderr.
#pragma once

#include <cstddef>
#include <string>

#include "render/gaussian_cloud.h"

namespace gradnav {

struct SplatReadReport {
  std::size_t num_read = 0;        // vertices in the file
  std::size_t num_dropped_nonfinite = 0;
};

enum class PlyFormat { kBinaryLittleEndian, kAscii };

// Dispatches on the extension: .ply or .splat.
GaussianCloud read_splat_file(const std::string& path, SplatReadReport* report = nullptr);
GaussianCloud read_ply(const std::string& path, SplatReadReport* report = nullptr);
GaussianCloud read_antimatter_splat(const std::string& path, SplatReadReport* report = nullptr);
// Writes atomically (temp file + rename). Normals are written when the cloud has them.
void write_ply(const std::string& path, const GaussianCloud& cloud, PlyFormat format = PlyFormat::kBinaryLittleEndian);

// What `gradnav scene info` prints.
struct CloudStats {
  std::size_t count = 0;
  int sh_degree = 0;
  Eigen::AlignedBox3f bounds;
  float opacity_min = 0, opacity_mean = 0, opacity_max = 0;      // activated
  float scale_min = 0, scale_median = 0, scale_max = 0;          // activated, largest axis per Gaussian, m
};
CloudStats compute_stats(const GaussianCloud& cloud);
std::string format_stats(const CloudStats& stats);  // a few human-readable lines

}  // namespace gradnav
