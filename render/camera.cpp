#include "render/camera.h"

#include <cmath>

#include "core/error.h"

namespace gradnav {

namespace {
constexpr double kDeg = M_PI / 180.0;
}

PinholeCamera PinholeCamera::from_fov(int width, int height, double hfov_deg, double vfov_deg) {
  if (!(hfov_deg > 0 && hfov_deg < 180 && vfov_deg > 0 && vfov_deg < 180))
    throw Error("camera: field of view must be in (0, 180) degrees, got " + std::to_string(hfov_deg) + " x " +
                std::to_string(vfov_deg));
  PinholeCamera c;
  c.width = width;
  c.height = height;
  c.fx = 0.5 * width / std::tan(0.5 * hfov_deg * kDeg);
  c.fy = 0.5 * height / std::tan(0.5 * vfov_deg * kDeg);
  c.cx = 0.5 * width;
  c.cy = 0.5 * height;
  c.validate();
  return c;
}

PinholeCamera PinholeCamera::paper_drone(int width, int height) {
  PinholeCamera c;
  c.width = 640;
  c.height = 360;
  c.fx = 462.956;
  c.fy = 463.002;
  c.cx = 323.076;
  c.cy = 181.184;
  return c.scaled_to(width, height);
}

PinholeCamera PinholeCamera::scaled_to(int new_width, int new_height) const {
  PinholeCamera c = *this;
  const double sx = double(new_width) / width, sy = double(new_height) / height;
  c.width = new_width;
  c.height = new_height;
  c.fx = fx * sx;
  c.cx = cx * sx;
  c.fy = fy * sy;
  c.cy = cy * sy;
  c.validate();
  return c;
}

double PinholeCamera::hfov_deg() const { return 2.0 * std::atan(0.5 * width / fx) / kDeg; }
double PinholeCamera::vfov_deg() const { return 2.0 * std::atan(0.5 * height / fy) / kDeg; }

void PinholeCamera::validate(const std::string& what) const {
  if (width < 1 || height < 1 || width > 16384 || height > 16384)
    throw Error(what + ": image size must be 1..16384 pixels, got " + std::to_string(width) + "x" +
                std::to_string(height));
  if (!(std::isfinite(fx) && std::isfinite(fy) && fx > 0 && fy > 0 && std::isfinite(cx) && std::isfinite(cy)))
    throw Error(what + ": focal lengths must be positive and finite (fx=" + std::to_string(fx) +
                ", fy=" + std::to_string(fy) + ")");
}

}  // namespace gradnav
