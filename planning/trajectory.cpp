#include "planning/trajectory.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/file_io.h"

namespace gradnav::planning {

TrajectorySample ReferenceTrajectory::at(double t) const {
  if (samples.empty()) throw Error("reference trajectory: query on an empty trajectory");
  if (t <= samples.front().t) return samples.front();
  if (t >= samples.back().t) return samples.back();
  const auto it = std::upper_bound(samples.begin(), samples.end(), t,
                                   [](double x, const TrajectorySample& s) { return x < s.t; });
  const TrajectorySample& b = *it;
  const TrajectorySample& a = *(it - 1);
  const double f = (t - a.t) / (b.t - a.t);
  TrajectorySample r;
  r.t = t;
  r.p_W = a.p_W + f * (b.p_W - a.p_W);
  r.v_W = a.v_W + f * (b.v_W - a.v_W);
  r.a_W = a.a_W + f * (b.a_W - a.a_W);
  return r;
}

std::string trajectory_yaml_path(const std::string& csv_path) {
  return std::filesystem::path(csv_path).replace_extension(".yaml").string();
}

void write_trajectory_csv(const std::string& path, const ReferenceTrajectory& tr) {
  std::string text = std::string(kTrajectoryCsvHeader) + "\n";
  char line[512];
  for (const TrajectorySample& s : tr.samples) {
    std::snprintf(line, sizeof line, "%.4f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n", s.t, s.p_W.x(), s.p_W.y(),
                  s.p_W.z(), s.v_W.x(), s.v_W.y(), s.v_W.z(), s.a_W.x(), s.a_W.y(), s.a_W.z());
    text += line;
  }
  write_text_atomic(path, text);
}

ReferenceTrajectory read_trajectory_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open reference trajectory");
  std::string line;
  if (!std::getline(in, line)) throw Error(path + ": empty file, expected the header '" + std::string(kTrajectoryCsvHeader) + "'");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line != kTrajectoryCsvHeader)
    throw Error(path + ": line 1: expected the header '" + std::string(kTrajectoryCsvHeader) + "', got '" + line + "'");
  ReferenceTrajectory tr;
  int lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    double v[10];
    int n = 0;
    std::size_t pos = 0;
    while (true) {
      const std::size_t comma = line.find(',', pos);
      const std::string field = line.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
      if (n >= 10) throw Error(path + ": line " + std::to_string(lineno) + ": more than 10 columns");
      char* end = nullptr;
      errno = 0;
      const double x = std::strtod(field.c_str(), &end);
      if (field.empty() || end != field.c_str() + field.size() || errno == ERANGE)
        throw Error(path + ": line " + std::to_string(lineno) + ": column " + std::to_string(n + 1) + ": '" + field +
                    "' is not a number");
      if (!std::isfinite(x))
        throw Error(path + ": line " + std::to_string(lineno) + ": column " + std::to_string(n + 1) + ": non-finite value");
      v[n++] = x;
      if (comma == std::string::npos) break;
      pos = comma + 1;
    }
    if (n != 10)
      throw Error(path + ": line " + std::to_string(lineno) + ": expected 10 columns (t,px,py,pz,vx,vy,vz,ax,ay,az), got " +
                  std::to_string(n));
    TrajectorySample s;
    s.t = v[0];
    s.p_W = {v[1], v[2], v[3]};
    s.v_W = {v[4], v[5], v[6]};
    s.a_W = {v[7], v[8], v[9]};
    if (!tr.samples.empty() && !(s.t > tr.samples.back().t))
      throw Error(path + ": line " + std::to_string(lineno) + ": time " + std::to_string(s.t) +
                  " does not increase (previous " + std::to_string(tr.samples.back().t) + ")");
    tr.samples.push_back(s);
  }
  if (tr.samples.empty()) throw Error(path + ": no samples after the header");
  return tr;
}

double integrated_squared_jerk(const ReferenceTrajectory& tr) {
  double J = 0.0;
  for (std::size_t k = 0; k + 1 < tr.samples.size(); ++k) {
    const double dt = tr.samples[k + 1].t - tr.samples[k].t;
    J += ((tr.samples[k + 1].a_W - tr.samples[k].a_W) / dt).squaredNorm() * dt;
  }
  return J;
}

double integrated_squared_jerk_from_positions(const ReferenceTrajectory& tr) {
  double J = 0.0;
  const auto& s = tr.samples;
  for (std::size_t k = 0; k + 3 < s.size(); ++k) {
    const double dt = (s[k + 3].t - s[k].t) / 3.0;
    const Eigen::Vector3d j = (s[k + 3].p_W - 3.0 * s[k + 2].p_W + 3.0 * s[k + 1].p_W - s[k].p_W) / (dt * dt * dt);
    J += j.squaredNorm() * dt;
  }
  return J;
}

ReferenceTrajectory constant_speed_polyline(const std::vector<Eigen::Vector3d>& path, double duration, double dt) {
  if (path.size() < 2 || !(duration > 0.0) || !(dt > 0.0)) throw Error("constant_speed_polyline: bad arguments");
  std::vector<double> cum{0.0};
  for (std::size_t i = 1; i < path.size(); ++i) cum.push_back(cum.back() + (path[i] - path[i - 1]).norm());
  const double L = cum.back();
  const int n = int(std::ceil(duration / dt - 1e-9));
  ReferenceTrajectory tr;
  std::size_t seg = 0;
  for (int k = 0; k <= n; ++k) {
    const double t = std::min(duration, k * dt);
    const double s = L * t / duration;
    while (seg + 2 < cum.size() && cum[seg + 1] < s) ++seg;
    const double len = cum[seg + 1] - cum[seg];
    const double f = len > 0 ? std::clamp((s - cum[seg]) / len, 0.0, 1.0) : 0.0;
    TrajectorySample smp;
    smp.t = t;
    smp.p_W = path[seg] + f * (path[seg + 1] - path[seg]);
    tr.samples.push_back(smp);
  }
  auto& S = tr.samples;
  for (std::size_t k = 0; k + 1 < S.size(); ++k) S[k].v_W = (S[k + 1].p_W - S[k].p_W) / (S[k + 1].t - S[k].t);
  for (std::size_t k = 0; k + 1 < S.size(); ++k) S[k].a_W = (S[k + 1].v_W - S[k].v_W) / (S[k + 1].t - S[k].t);
  return tr;
}

}  // namespace gradnav::planning
