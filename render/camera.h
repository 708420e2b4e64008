// Pinhole camera intrinsics (no distortion), OpenCV axes (core/conventions.h). A pixel (u, v) covers
// [u, u+1) x [v, v+1); a point p_C projects to (fx * x/z + cx, fy * y/z + cy) in those continuous coordinates.
#pragma once

#include <string>

namespace gradnav {

struct PinholeCamera {
  int width = 64;
  int height = 36;
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;

  // From full horizontal and vertical fields of view in degrees, principal point at the image centre.
  static PinholeCamera from_fov(int width, int height, double hfov_deg, double vfov_deg);
  // The paper drone's camera (reference §5.2: 640x360, fx 462.956, fy 463.002, cx 323.076, cy 181.184;
  // HFOV ~69.3 deg, VFOV ~42.5 deg) rescaled to width x height.
  static PinholeCamera paper_drone(int width, int height);
  // The same camera resampled to another resolution (intrinsics scale with the image).
  PinholeCamera scaled_to(int new_width, int new_height) const;

  double hfov_deg() const;
  double vfov_deg() const;
  // Throws gradnav::Error naming `what` if the size or intrinsics are not usable.
  void validate(const std::string& what = "camera") const;
};

}  // namespace gradnav
