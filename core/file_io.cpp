#include "core/file_io.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace gradnav {

namespace fs = std::filesystem;

std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot read");
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string temp_path_beside(const std::string& target) {
  // The pid separates processes, the counter threads and calls of one process, the clock reuses of a pid.
  static std::atomic<unsigned> counter{0};
  const fs::path p(target);
  std::ostringstream name;
  name << ".tmp." << ::getpid() << "-" << counter++ << "-"
       << std::chrono::steady_clock::now().time_since_epoch().count() << "." << p.filename().string();
  return (p.parent_path() / name.str()).string();
}

void write_file_atomic(const std::string& path, const std::function<void(const std::string& tmp_path)>& write) {
  const std::string tmp = temp_path_beside(path);
  std::error_code ec;
  try {
    write(tmp);
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    const std::string why = ec.message();
    fs::remove(tmp, ec);
    throw Error(path + ": cannot replace the file: " + why);
  }
}

void write_text_atomic(const std::string& path, const std::string& content) {
  write_file_atomic(path, [&](const std::string& tmp) {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) throw Error(path + ": cannot write: " + std::strerror(errno));
    bool ok = std::fwrite(content.data(), 1, content.size(), f) == content.size();
    ok = (std::fclose(f) == 0) && ok;
    if (!ok) throw Error(path + ": write failed: " + std::strerror(errno));
  });
}

}  // namespace gradnav
