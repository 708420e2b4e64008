// CPU 3D Gaussian Splatting forward pass (Kerbl et al. 2023), batched over camera poses.
//
// Per camera: frustum culling; EWA projection of each 3D covariance with the 0.3-pixel low-pass dilation;
// view-dependent colour from SH (degree 0-3); one depth sort; then, a batch of splats at a time front to back,
// binning of each splat into the pixel blocks that its exact 1/255 support reaches, row by row, and alpha
// compositing, one block per SIMD register (4x4 pixels on AVX-512 machines, 4x2 on AVX2/SSE ones), with alpha
// clamped to 0.99, contributions below 1/255 skipped, early stop once the transmittance falls below 1e-4 (and no
// more batches once every pixel has stopped). Every pixel sees the same splats in the same order as in the
// per-pixel definition of 3DGS, so the batches, binning and block shape change only speed, never a pixel.
//
// Outputs per camera, row-major [height, width] (row 0 = top), in ImageBatch:
//   rgb   [N, H, W, 3]  composited colour + T_final * background
//   depth [N, H, W]     alpha-normalized expected depth along the optical axis (z_C), metres; 0 where alpha = 0
//   alpha [N, H, W]     accumulated opacity, 1 - T_final
// Each camera is rendered by one thread with a fixed operation order, so results are bit-identical for any
// thread count. The renderer keeps a reference to nothing: it copies what it needs from the cloud.
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "render/camera.h"
#include "render/gaussian_cloud.h"
#include "render/spherical_harmonics.h"  // eval_sh_color

namespace gradnav {

// What a render lost to its clipping planes: Gaussians in a camera's view cone (1.3x its field of view) whose depth
// z_C was below near_plane or above far_plane, and all Gaussians in the view cone, summed over the cameras of one
// render() call. One warning line goes to stderr the first time a render loses any Gaussian to the far plane or
// more than 1 % of those in view to the near plane (a drone beside a wall always loses a few): once per renderer,
// and once per process for the same splat and planes (a training's validations build fresh renderers).
struct RenderReport {
  std::size_t lost_near = 0, lost_far = 0, in_view = 0;
};

struct RenderOptions {
  Eigen::Vector3f background = Eigen::Vector3f::Zero();
  bool rgb = true;
  bool depth = true;
  bool alpha = true;
  float near_plane = 0.05f;  // m; Gaussians closer than this to the camera are culled
  float far_plane = 100.0f;  // m; scenes set it from their size (SceneSpec::render_far_plane())
  int num_threads = 0;       // 0 = all cores (omp_get_max_threads)
  RenderReport* report = nullptr;  // optional: receives the counts above
};

struct ImageBatch {
  int num_images = 0, width = 0, height = 0;
  std::vector<float> rgb, depth, alpha;  // empty when not requested
  std::size_t pixels() const { return std::size_t(width) * height; }
  const float* rgb_of(int i) const { return rgb.data() + std::size_t(i) * pixels() * 3; }
  const float* depth_of(int i) const { return depth.data() + std::size_t(i) * pixels(); }
  const float* alpha_of(int i) const { return alpha.data() + std::size_t(i) * pixels(); }
};

class SplatRenderer {
 public:
  explicit SplatRenderer(const GaussianCloud& cloud);
  ~SplatRenderer();
  SplatRenderer(SplatRenderer&&) noexcept;
  SplatRenderer& operator=(SplatRenderer&&) noexcept;

  // Renders one image per camera pose T_WC (p_W = T_WC p_C, OpenCV camera axes) into `out`, resizing it.
  void render(const PinholeCamera& camera, const std::vector<Eigen::Isometry3d>& T_WC, ImageBatch* out,
              const RenderOptions& options = {}) const;
  ImageBatch render(const PinholeCamera& camera, const std::vector<Eigen::Isometry3d>& T_WC,
                    const RenderOptions& options = {}) const;

  std::size_t size() const;
  int sh_degree() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gradnav
