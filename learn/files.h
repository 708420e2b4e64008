// Small file and text helpers of the training programs: whole text files in, results out atomically (a temp file
// renamed over the target, so a reader never sees half a file), durations for progress lines.
#pragma once

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "render/error.h"

namespace gradnav::learn {

inline std::string read_text(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw Error(path + ": cannot read");
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

inline void write_text_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    if (!f) throw Error(path + ": cannot write");
    f << text;
  }
  std::filesystem::rename(tmp, path);
}

// "3m07s", "1h02m"; "--" when unknown.
inline std::string fmt_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "--";
  char b[32];
  const int t = int(s + 0.5);
  if (t >= 3600) std::snprintf(b, sizeof b, "%dh%02dm", t / 3600, (t / 60) % 60);
  else std::snprintf(b, sizeof b, "%dm%02ds", t / 60, t % 60);
  return b;
}

}  // namespace gradnav::learn
