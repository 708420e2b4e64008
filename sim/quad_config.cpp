#include "sim/quad_config.h"

#include <sstream>

#include "core/conventions.h"
#include "core/error.h"

namespace gradnav::sim {

namespace {

Range read_range(const yaml::Reader& r, double lo, double hi) {
  const auto v = r.as_doubles(2);
  if (v[0] > v[1]) r.fail("expected [lo, hi] with lo <= hi");
  if (v[0] < lo || v[1] > hi) {
    std::ostringstream s;
    s << "range must lie within [" << lo << ", " << hi << "]";
    r.fail(s.str());
  }
  return {v[0], v[1]};
}

Eigen::Vector3d read_positive_vec3(const yaml::Reader& r, double hi) {
  const Eigen::Vector3d v = r.as_vec3();
  for (int i = 0; i < 3; ++i)
    if (!(v[i] > 0.0) || v[i] > hi) r.fail("every component must lie in (0, " + std::to_string(hi) + "]");
  return v;
}

}  // namespace

double QuadConfig::hover_thrust() const { return mass * kGravity / max_thrust; }

QuadConfig QuadConfig::from_yaml(const yaml::Reader& node) {
  node.check_keys({"mass", "max_thrust", "inertia", "rate_kp_over_inertia", "rate_kd_over_inertia",
                   "drag_coefficient", "drag_area", "air_density", "body_rate_delay", "thrust_delay",
                   "thrust_noise_std", "body_rate_noise_std", "max_body_rate", "thrust_range"});
  QuadConfig c;
  if (node.has("mass")) c.mass = node.child("mass").as_double_in(1e-3, 1e3);
  if (node.has("max_thrust")) c.max_thrust = node.child("max_thrust").as_double_in(1e-3, 1e5);
  if (node.has("inertia")) c.inertia = read_positive_vec3(node.child("inertia"), 1e3);
  if (node.has("rate_kp_over_inertia"))
    c.rate_kp_over_inertia = read_positive_vec3(node.child("rate_kp_over_inertia"), 300.0);
  if (node.has("rate_kd_over_inertia")) {
    c.rate_kd_over_inertia = node.child("rate_kd_over_inertia").as_vec3();
    if (c.rate_kd_over_inertia.minCoeff() < 0.0 || c.rate_kd_over_inertia.maxCoeff() > 0.5)
      node.child("rate_kd_over_inertia").fail("every component must lie in [0, 0.5]");
  }
  if (node.has("drag_coefficient")) c.drag_coefficient = node.child("drag_coefficient").as_double_in(0.0, 10.0);
  if (node.has("drag_area")) c.drag_area = node.child("drag_area").as_double_in(0.0, 10.0);
  if (node.has("air_density")) c.air_density = node.child("air_density").as_double_in(0.0, 10.0);
  if (node.has("body_rate_delay")) c.body_rate_delay = node.child("body_rate_delay").as_double_in(1e-3, 1.0);
  if (node.has("thrust_delay")) c.thrust_delay = node.child("thrust_delay").as_double_in(1e-3, 1.0);
  if (node.has("thrust_noise_std")) c.thrust_noise_std = node.child("thrust_noise_std").as_double_in(0.0, 1.0);
  if (node.has("body_rate_noise_std"))
    c.body_rate_noise_std = node.child("body_rate_noise_std").as_double_in(0.0, 10.0);
  if (node.has("max_body_rate")) c.max_body_rate = read_positive_vec3(node.child("max_body_rate"), 50.0);
  if (node.has("thrust_range")) c.thrust_range = read_range(node.child("thrust_range"), 0.0, 1.0);
  if (c.max_thrust * c.thrust_range.hi <= c.mass * kGravity) {
    std::ostringstream s;
    s << "max_thrust * thrust_range.hi = " << c.max_thrust * c.thrust_range.hi << " N cannot lift mass " << c.mass
      << " kg (needs more than " << c.mass * kGravity << " N)";
    node.fail(s.str());
  }
  return c;
}

DomainRandomizationConfig DomainRandomizationConfig::from_yaml(const yaml::Reader& node) {
  node.check_keys({"enabled", "mass", "max_thrust", "inertia_xy", "inertia_z", "thrust_delay", "body_rate_delay",
                   "drag_coefficient"});
  DomainRandomizationConfig d;
  d.enabled = node.get("enabled", d.enabled);
  if (node.has("mass")) d.mass = read_range(node.child("mass"), 1e-3, 1e3);
  if (node.has("max_thrust")) d.max_thrust = read_range(node.child("max_thrust"), 1e-3, 1e5);
  if (node.has("inertia_xy")) d.inertia_xy = read_range(node.child("inertia_xy"), 1e-6, 1e3);
  if (node.has("inertia_z")) d.inertia_z = read_range(node.child("inertia_z"), 1e-6, 1e3);
  if (node.has("thrust_delay")) d.thrust_delay = read_range(node.child("thrust_delay"), 1e-3, 1.0);
  if (node.has("body_rate_delay")) d.body_rate_delay = read_range(node.child("body_rate_delay"), 1e-3, 1.0);
  if (node.has("drag_coefficient")) d.drag_coefficient = read_range(node.child("drag_coefficient"), 0.0, 10.0);
  return d;
}

}  // namespace gradnav::sim
