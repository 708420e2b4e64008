// Helpers shared by the training command families (cli_learn.cpp, cli_experiment.cpp, cli_encoder.cpp): text
// files in and out (core/file_io.h: results written atomically), the training environment a config asks for,
// and durations for progress lines.
#pragma once

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

#include "core/error.h"
#include "core/file_io.h"
#include "learn/hover_env.h"
#include "learn/train_config.h"

namespace gradnav::cli {

// "3m07s", "1h02m"; "--" when unknown.
inline std::string fmt_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "--";
  char b[32];
  const int t = int(s + 0.5);
  if (t >= 3600) std::snprintf(b, sizeof b, "%dh%02dm", t / 3600, (t / 60) % 60);
  else std::snprintf(b, sizeof b, "%dm%02ds", t / 60, t % 60);
  return b;
}

// sim::NavEnv(config), with the scene and its planned reference trajectory loaded once per process and scene
// (experiment programs build many envs of the same scenes; planning is the slow part). Defined in run_lib.cpp.
std::unique_ptr<sim::NavEnv> make_nav_env(const sim::NavEnvConfig& config);

inline std::unique_ptr<learn::TrainEnv> make_env(const learn::TrainConfig& cfg) {
  if (cfg.task == "hover") return std::make_unique<learn::HoverEnv>(cfg.hover);
  return std::make_unique<learn::NavEnvAdapter>(make_nav_env(cfg.env));
}

}  // namespace gradnav::cli
