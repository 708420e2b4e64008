// The quintic B-spline and the reference-trajectory CSV.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "planning/bspline.h"
#include "planning/trajectory.h"
#include "planning/trajectory_opt.h"

using namespace gradnav;
using namespace gradnav::planning;

TEST_CASE("quintic B-spline: partition of unity, C4 continuity, rest at repeated end points", "[planning][bspline]") {
  for (double u : {0.0, 0.3, 1.0}) {
    const auto w = quintic_bspline_weights(u, 0);
    double s = 0;
    for (double x : w) s += x;
    CHECK(s == Approx(1.0));
  }
  QuinticBSpline sp;
  sp.knot_dt = 0.4;
  for (int i = 0; i < 5; ++i) sp.control_points.push_back(Eigen::Vector3d::Zero());
  sp.control_points.push_back({1, 2, 0});
  sp.control_points.push_back({2, -1, 1});
  sp.control_points.push_back({3, 0, 0.5});
  for (int i = 0; i < 5; ++i) sp.control_points.push_back({4, 0, 0});
  for (int order = 0; order <= 4; ++order)
    for (int s = 1; s < sp.num_segments(); ++s) {
      const double t = s * sp.knot_dt;
      const Eigen::Vector3d left = sp.evaluate(t - 1e-9, order), right = sp.evaluate(t + 1e-9, order);
      INFO("order " << order << " at knot " << s);
      CHECK((left - right).norm() < 1e-4 * (1.0 + left.norm()));
    }
  CHECK(sp.evaluate(0.0).norm() < 1e-12);
  CHECK(sp.evaluate(0.0, 1).norm() < 1e-12);
  CHECK(sp.evaluate(0.0, 2).norm() < 1e-12);
  CHECK((sp.evaluate(sp.duration()) - Eigen::Vector3d(4, 0, 0)).norm() < 1e-12);
  CHECK(sp.evaluate(sp.duration(), 1).norm() < 1e-12);
  // Velocity is the derivative of position.
  const double t = 1.234, eps = 1e-6;
  CHECK((sp.evaluate(t, 1) - (sp.evaluate(t + eps) - sp.evaluate(t - eps)) / (2 * eps)).norm() < 1e-5);
}

TEST_CASE("trajectory CSV: write, read back, and clear errors", "[planning][csv]") {
  const auto dir = std::filesystem::temp_directory_path() / "gradnav_test_traj";
  std::filesystem::create_directories(dir);
  QuinticBSpline sp;
  sp.knot_dt = 0.25;
  for (int i = 0; i < 5; ++i) sp.control_points.push_back({0, 0, 1});
  sp.control_points.push_back({1, 0.5, 1.2});
  for (int i = 0; i < 5; ++i) sp.control_points.push_back({2, 0, 1});
  const ReferenceTrajectory tr = sample_trajectory(sp, 0.05);
  REQUIRE(tr.size() == 31);  // 6 segments * 0.25 s = 1.5 s, every 0.05 s, both ends
  const std::string path = (dir / "traj.csv").string();
  write_trajectory_csv(path, tr);
  const ReferenceTrajectory back = read_trajectory_csv(path);
  REQUIRE(back.size() == tr.size());
  for (std::size_t k = 0; k < tr.size(); ++k) {
    CHECK(back.samples[k].t == Approx(tr.samples[k].t).margin(1e-4));
    CHECK((back.samples[k].p_W - tr.samples[k].p_W).norm() < 1e-5);
    CHECK((back.samples[k].v_W - tr.samples[k].v_W).norm() < 1e-5);
    CHECK((back.samples[k].a_W - tr.samples[k].a_W).norm() < 1e-5);
  }
  CHECK(trajectory_yaml_path(path) == (dir / "traj.yaml").string());
  CHECK((back.at(0.725).p_W - 0.5 * (tr.samples[14].p_W + tr.samples[15].p_W)).norm() < 1e-5);

  auto write = [&](const std::string& text) {
    std::ofstream(path) << text;
    return path;
  };
  auto error_of = [&](const std::string& text) {
    try {
      read_trajectory_csv(write(text));
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK_THAT(error_of("t,x,y\n"), Catch::Contains("line 1") && Catch::Contains("expected the header"));
  CHECK_THAT(error_of("t,px,py,pz,vx,vy,vz,ax,ay,az\n0,1,2,3\n"), Catch::Contains("line 2") && Catch::Contains("10 columns"));
  CHECK_THAT(error_of("t,px,py,pz,vx,vy,vz,ax,ay,az\n0,1,2,3,4,5,6,7,8,abc\n"),
             Catch::Contains("line 2") && Catch::Contains("column 10") && Catch::Contains("not a number"));
  CHECK_THAT(error_of("t,px,py,pz,vx,vy,vz,ax,ay,az\n0.1,0,0,0,0,0,0,0,0,0\n0.1,0,0,0,0,0,0,0,0,0\n"),
             Catch::Contains("line 3") && Catch::Contains("does not increase"));
  CHECK_THAT(error_of("t,px,py,pz,vx,vy,vz,ax,ay,az\n"), Catch::Contains("no samples"));
  CHECK_THAT(error_of("t,px,py,pz,vx,vy,vz,ax,ay,az\n0,nan,0,0,0,0,0,0,0,0\n"), Catch::Contains("non-finite"));
  CHECK_THROWS_WITH(read_trajectory_csv((dir / "missing.csv").string()), Catch::Contains("cannot open"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("integrated squared jerk: zero for constant acceleration, positive at a corner", "[planning][jerk]") {
  ReferenceTrajectory tr;
  for (int k = 0; k <= 20; ++k) {
    TrajectorySample s;
    s.t = 0.05 * k;
    s.p_W = {0.5 * s.t * s.t, 0, 0};
    s.a_W = {1, 0, 0};
    tr.samples.push_back(s);
  }
  CHECK(integrated_squared_jerk(tr) == Approx(0.0).margin(1e-12));
  CHECK(integrated_squared_jerk_from_positions(tr) == Approx(0.0).margin(1e-6));
  const ReferenceTrajectory corner = constant_speed_polyline({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}}, 2.0, 0.05);
  CHECK(integrated_squared_jerk_from_positions(corner) > 1.0);
  CHECK((corner.samples.back().p_W - Eigen::Vector3d(1, 1, 0)).norm() < 1e-9);
}
