// The one place that owns gradnav's conventions (DESIGN §3). Every module includes this header instead of
// restating a frame, an axis order or a constant. tests/core/test_conventions.cpp pins each of them.
// It lives in core/, not render/: the frames, the [w, x, y, z] order, dt and gravity are the whole project's
// (planning's sample time, sim's dynamics, learn's poses), and the camera frame and mount are part of the
// vehicle's frame tree (sim places the camera with T_WB T_BC); render/ only consumes them.
//
//  - Units: SI (m, s, kg, rad).
//  - World W: z up, gravity (0, 0, -9.81); x runs along the course from start to goal, y left.
//  - Body B: FLU (x forward = camera side, y left, z up); collective thrust along +z_B.
//  - Quaternion q_WB: Hamilton, stored [w, x, y, z] everywhere (tensors, files, logs); v_W = R(q_WB) v_B.
//  - Angular velocity omega_B is in the body frame; q_dot = 1/2 q (x) (0, omega_B).
//  - Camera C: OpenCV (x right, y down, z forward along the optical axis). Pixel (u, v) has its centre at
//    (u + 0.5, v + 0.5); row 0 is the top of the image.
//  - Mount T_BC (the paper's drone): 0.152 m forward, 0.031 m left, 0.012 m up, optical axis pitched 8 deg up.
#pragma once

#include <Eigen/Geometry>

namespace gradnav {

// Time: 20 Hz policy, 10 physics substeps of 5 ms.
inline constexpr double kPolicyDt = 0.05;
inline constexpr int kPhysicsSubsteps = 10;
inline constexpr double kGravity = 9.81;
inline const Eigen::Vector3d kGravity_W{0.0, 0.0, -kGravity};

// Quaternions are stored [w, x, y, z]. Eigen's coeffs() are [x, y, z, w], so never copy raw coeffs():
// convert through these two functions.
inline Eigen::Quaterniond quat_from_wxyz(double w, double x, double y, double z) {
  return Eigen::Quaterniond(w, x, y, z);  // Eigen's 4-scalar constructor is (w, x, y, z)
}
inline Eigen::Quaterniond quat_from_wxyz(const double* wxyz) {
  return Eigen::Quaterniond(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
}
inline Eigen::Vector4d quat_to_wxyz(const Eigen::Quaterniond& q) { return {q.w(), q.x(), q.y(), q.z()}; }

// Body attitude from ZYX Euler angles (yaw about z_W, then pitch about y, then roll about x).
// In FLU a positive pitch tips the nose down (+x_B toward -z_W) and the thrust axis toward +x_W.
inline Eigen::Quaterniond quat_from_rpy(double roll, double pitch, double yaw) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
}

// Camera mount of the paper's drone (reference §5.3, converted from FRD to FLU and re-orthonormalised).
inline constexpr double kCameraMountForward = 0.152;  // m along +x_B
inline constexpr double kCameraMountLeft = 0.031;     // m along +y_B
inline constexpr double kCameraMountUp = 0.012;       // m along +z_B
inline constexpr double kCameraPitchUpDeg = 8.0;      // optical axis above x_B

// R_BC for an optical axis pitched `pitch_up_rad` above x_B: columns are the camera axes in B.
// x_C = -y_B (right), z_C = (cos, 0, sin) (forward, tilted up), y_C = z_C x x_C (down).
inline Eigen::Matrix3d camera_rotation_BC(double pitch_up_rad) {
  const double c = std::cos(pitch_up_rad), s = std::sin(pitch_up_rad);
  Eigen::Matrix3d R_BC;
  R_BC.col(0) = Eigen::Vector3d(0.0, -1.0, 0.0);
  R_BC.col(2) = Eigen::Vector3d(c, 0.0, s);
  R_BC.col(1) = R_BC.col(2).cross(R_BC.col(0));
  return R_BC;
}

// T_BC: camera pose in the body frame (p_B = T_BC p_C).
inline Eigen::Isometry3d default_camera_mount_T_BC() {
  Eigen::Isometry3d T_BC = Eigen::Isometry3d::Identity();
  T_BC.linear() = camera_rotation_BC(kCameraPitchUpDeg * M_PI / 180.0);
  T_BC.translation() = Eigen::Vector3d(kCameraMountForward, kCameraMountLeft, kCameraMountUp);
  return T_BC;
}

// T_WB from a position and a [w, x, y, z] attitude.
inline Eigen::Isometry3d pose_T_WB(const Eigen::Vector3d& p_W, const Eigen::Quaterniond& q_WB) {
  Eigen::Isometry3d T_WB = Eigen::Isometry3d::Identity();
  T_WB.linear() = q_WB.normalized().toRotationMatrix();
  T_WB.translation() = p_W;
  return T_WB;
}

}  // namespace gradnav
