// Atomic file replacement (core/file_io.h): the target holds the old or the new content, never a part, and no
// temporary file is left behind, whether the write succeeds or fails.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "core/error.h"
#include "core/file_io.h"
#include "tests/temp_dir.h"

namespace fs = std::filesystem;
using Catch::Contains;
using gradnav::test::TempDir;

namespace {

std::size_t entries(const fs::path& dir) {
  return std::size_t(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

}  // namespace

TEST_CASE("write_text_atomic writes and replaces a file, bytes unchanged", "[file_io]") {
  TempDir tmp("core_file_io");
  const std::string path = (tmp.dir / "table.md").string();
  gradnav::write_text_atomic(path, "old\n");
  CHECK(gradnav::read_text(path) == "old\n");
  const std::string bytes("a\0b\r\nc", 6);
  gradnav::write_text_atomic(path, bytes);
  CHECK(gradnav::read_text(path) == bytes);
  CHECK(entries(tmp.dir) == 1);
}

TEST_CASE("a failing writer leaves the old file and no temporary file", "[file_io]") {
  TempDir tmp("core_file_io");
  const std::string path = (tmp.dir / "ckpt.pt").string();
  gradnav::write_text_atomic(path, "old");
  CHECK_THROWS_WITH(gradnav::write_file_atomic(path,
                                               [&](const std::string& t) {
                                                 std::ofstream(t) << "half";
                                                 throw gradnav::Error(path + ": cannot write");
                                               }),
                    Contains(path));
  CHECK(gradnav::read_text(path) == "old");
  CHECK(entries(tmp.dir) == 1);
}

TEST_CASE("an unwritable destination is an Error naming it", "[file_io]") {
  TempDir tmp("core_file_io");
  const std::string bad = (tmp.dir / "no_such_dir" / "x.csv").string();
  CHECK_THROWS_AS(gradnav::write_text_atomic(bad, "x"), gradnav::Error);
  CHECK_THROWS_WITH(gradnav::write_text_atomic(bad, "x"), Contains(bad));
  CHECK_THROWS_WITH(gradnav::read_text(bad), Contains(bad) && Contains("cannot read"));
  // A target that cannot be replaced (a non-empty folder of that name): the rename fails, nothing is left.
  const fs::path folder = tmp.dir / "taken";
  fs::create_directories(folder / "inside");
  CHECK_THROWS_WITH(gradnav::write_text_atomic(folder.string(), "x"), Contains(folder.string()));
  CHECK(entries(tmp.dir) == 1);
}

TEST_CASE("temporary names are beside the target, keep its extension and never repeat", "[file_io]") {
  const std::string a = gradnav::temp_path_beside("/some/dir/view.png");
  CHECK(fs::path(a).parent_path() == "/some/dir");
  CHECK(fs::path(a).extension() == ".png");
  CHECK(fs::path(a).filename().string().rfind(".tmp.", 0) == 0);
  // Concurrent writers of the same target each get their own temporary file.
  TempDir tmp("core_file_io");
  const std::string path = (tmp.dir / "same.txt").string();
  std::vector<std::thread> threads;
  for (int i = 0; i < 8; ++i)
    threads.emplace_back([&, i] {
      for (int k = 0; k < 20; ++k) gradnav::write_text_atomic(path, std::string(1000, char('a' + i)));
    });
  for (auto& t : threads) t.join();
  const std::string last = gradnav::read_text(path);
  CHECK(last.size() == 1000);
  CHECK(last == std::string(1000, last[0]));
  CHECK(entries(tmp.dir) == 1);
}
