// A scratch folder for one test case: <system temp>/gradnav_<tag>_<pid>, empty at the start and removed with its
// contents at the end. The pid keeps concurrent test processes apart; the tag, two folders of one process.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

namespace gradnav::test {

struct TempDir {
  std::filesystem::path dir;

  explicit TempDir(const std::string& tag)
      : dir(std::filesystem::temp_directory_path() / ("gradnav_" + tag + "_" + std::to_string(::getpid()))) {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);  // a folder left by a killed run of the same pid
    std::filesystem::create_directories(dir);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  std::string path(const std::string& name) const { return (dir / name).string(); }
};

}  // namespace gradnav::test
