// Pins the conventions of core/conventions.h (DESIGN §3): if one of these fails, a frame or an order changed.
#include <catch2/catch.hpp>

#include "core/conventions.h"

using namespace gradnav;

TEST_CASE("quaternions are stored [w, x, y, z] and rotate body vectors into the world", "[conventions]") {
  const double wxyz[4] = {std::cos(M_PI / 4), 0, 0, std::sin(M_PI / 4)};  // +90 deg about z
  const Eigen::Quaterniond q = quat_from_wxyz(wxyz);
  CHECK(q.w() == Approx(wxyz[0]));
  CHECK(q.z() == Approx(wxyz[3]));
  CHECK(quat_to_wxyz(q)[3] == Approx(wxyz[3]));
  const Eigen::Vector3d x_B_in_W = q * Eigen::Vector3d::UnitX();  // v_W = R(q_WB) v_B
  CHECK(x_B_in_W.isApprox(Eigen::Vector3d::UnitY(), 1e-12));      // yawing left turns forward into +y (left)
}

TEST_CASE("FLU: positive pitch tips the nose down and the thrust axis toward +x_W", "[conventions]") {
  const Eigen::Quaterniond q = quat_from_rpy(0, 0.3, 0);
  const Eigen::Vector3d nose_W = q * Eigen::Vector3d::UnitX(), thrust_W = q * Eigen::Vector3d::UnitZ();
  CHECK(nose_W.z() < 0);
  CHECK(thrust_W.x() > 0);
  const Eigen::Quaterniond yaw = quat_from_rpy(0, 0, 0.5);
  CHECK(std::atan2((yaw * Eigen::Vector3d::UnitX()).y(), (yaw * Eigen::Vector3d::UnitX()).x()) == Approx(0.5));
  CHECK(kGravity_W.z() == Approx(-9.81));
  CHECK(kPolicyDt / kPhysicsSubsteps == Approx(0.005));
}

TEST_CASE("camera mount: OpenCV axes, 8 degrees up, at the paper's offset", "[conventions]") {
  const Eigen::Isometry3d T_BC = default_camera_mount_T_BC();
  const Eigen::Matrix3d R = T_BC.linear();
  CHECK((R.transpose() * R).isIdentity(1e-12));
  CHECK(R.determinant() == Approx(1.0));
  const Eigen::Vector3d z_C = R.col(2), x_C = R.col(0), y_C = R.col(1);
  CHECK(std::atan2(z_C.z(), z_C.x()) * 180 / M_PI == Approx(8.0));  // optical axis pitched up
  CHECK(x_C.isApprox(-Eigen::Vector3d::UnitY()));                   // image right = body right
  CHECK(y_C.z() < -0.9);                                             // image down = body down
  CHECK(T_BC.translation().isApprox(Eigen::Vector3d(0.152, 0.031, 0.012)));
}
