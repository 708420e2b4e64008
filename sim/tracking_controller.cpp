#include "sim/tracking_controller.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <ATen/ATen.h>
#include <Eigen/Geometry>

#include "core/conventions.h"

namespace gradnav::sim {

at::Tensor tracking_action(NavEnv& env, const TrackingGains& g) {
  const int64_t n = env.num_envs();
  const QuadState& s = env.state();
  const at::Tensor x = at::cat({s.p_W, s.v_W, s.q_WB}, 1).detach().to(at::kDouble).contiguous();
  const at::Tensor P = at::cat({env.params().mass, env.params().max_thrust}, 1).to(at::kDouble).contiguous();
  const double* xs = x.data_ptr<double>();
  const double* ps = P.data_ptr<double>();
  const auto& ref = env.reference().samples;
  const auto idx = env.reference_index();
  const double yaw_course = env.scene().start_yaw;
  std::vector<double> u(4 * n);
  for (int64_t i = 0; i < n; ++i) {
    const double* r = xs + 10 * i;
    const Eigen::Vector3d p(r[0], r[1], r[2]), v(r[3], r[4], r[5]);
    Eigen::Quaterniond q(r[6], r[7], r[8], r[9]);
    if (!p.allFinite() || !v.allFinite() || !(q.norm() > 1e-6)) continue;  // diverged: zero command
    q.normalize();
    const auto& target = ref[std::min(idx[i] + std::size_t(g.lookahead), ref.size() - 1)];
    Eigen::Vector3d a_des = target.a_W + g.position * (target.p_W - p) + g.velocity * (target.v_W - v);
    a_des.z() += kGravity;
    // Limit the tilt of the commanded thrust axis.
    a_des.z() = std::max(a_des.z(), 0.3 * kGravity);
    const double horiz = a_des.head<2>().norm(), max_h = a_des.z() * std::tan(g.max_tilt);
    if (horiz > max_h) a_des.head<2>() *= max_h / horiz;
    const Eigen::Matrix3d R = q.toRotationMatrix();
    const Eigen::Vector3d z_B = R.col(2), z_des = a_des.normalized();
    const double mass = ps[2 * i], max_thrust = ps[2 * i + 1];
    const double c = mass * a_des.dot(z_B) / max_thrust;
    const Eigen::Vector3d e_B = R.transpose() * z_B.cross(z_des);
    const double yaw = std::atan2(R(1, 0), R(0, 0));
    const double yaw_err = std::remainder(yaw_course - yaw, 2.0 * M_PI);
    u[4 * i + 0] = g.attitude * e_B.x();
    u[4 * i + 1] = g.attitude * e_B.y();
    u[4 * i + 2] = g.yaw * yaw_err;
    u[4 * i + 3] = c;
  }
  const at::Tensor command = at::from_blob(u.data(), {n, 4}, at::kDouble).clone();
  return env.dynamics().action_from_command(command).clamp(-1.0, 1.0).to(s.p_W.scalar_type());
}

}  // namespace gradnav::sim
