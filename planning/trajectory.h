// A reference trajectory as the simulator consumes it: samples at a fixed time step (kPolicyDt,
// core/conventions.h) of time t (s), position p_W (m), velocity v_W (m/s) and acceleration a_W (m/s^2), in
// the world frame.
//
// File format: CSV with the header line "t,px,py,pz,vx,vy,vz,ax,ay,az" and one sample per line; t starts at 0
// and increases strictly. The planner writes a YAML beside it (same stem, .yaml) with the parameters it came
// from (planner.h); the reader does not need it.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace gradnav::planning {

struct TrajectorySample {
  double t = 0.0;
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_W = Eigen::Vector3d::Zero();
};

struct ReferenceTrajectory {
  std::vector<TrajectorySample> samples;

  bool empty() const { return samples.empty(); }
  std::size_t size() const { return samples.size(); }
  double duration() const { return samples.empty() ? 0.0 : samples.back().t - samples.front().t; }
  // Linear interpolation between samples, clamped to the ends. Throws on an empty trajectory.
  TrajectorySample at(double t) const;
};

inline constexpr const char* kTrajectoryCsvHeader = "t,px,py,pz,vx,vy,vz,ax,ay,az";

// Writes atomically; throws gradnav::Error naming the path on failure.
void write_trajectory_csv(const std::string& path, const ReferenceTrajectory& trajectory);
// Throws gradnav::Error naming the file and line for a missing file, a wrong header, a wrong column count, a
// non-number, a non-finite value, or times that do not increase strictly.
ReferenceTrajectory read_trajectory_csv(const std::string& path);
// "dir/traj.csv" -> "dir/traj.yaml".
std::string trajectory_yaml_path(const std::string& csv_path);

// Integrated squared jerk, sum_k |(a_{k+1} - a_k) / dt_k|^2 dt_k, from the samples' accelerations.
double integrated_squared_jerk(const ReferenceTrajectory& trajectory);
// Integrated squared jerk from positions only (third finite differences), for trajectories whose a_W is not
// trustworthy (a polyline traversed at constant speed).
double integrated_squared_jerk_from_positions(const ReferenceTrajectory& trajectory);

// The raw-path baseline: the polyline traversed at constant speed in `duration` seconds, sampled every dt;
// v and a by finite differences.
ReferenceTrajectory constant_speed_polyline(const std::vector<Eigen::Vector3d>& path_W, double duration, double dt);

}  // namespace gradnav::planning
