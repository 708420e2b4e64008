// `gradnav plan` on scenes it cannot plan (issue 8, "config and CLI"): a start inside an obstacle, an enclosed
// goal, a missing or malformed scene. The binary itself runs (std::system), so what is checked is what a user
// sees: exit code 2 (a gradnav::Error, experiments/gradnav_main.cpp), one "gradnav: ..." line on stderr that
// names the problem, no crash and no output file.
#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "planning_test_scenes.h"
#include "render/scene.h"
#include "render/splat_io.h"
#include "tests/temp_dir.h"

namespace fs = std::filesystem;
using namespace gradnav;
using gradnav::test::TempDir;

namespace {

// The gradnav binary of this build tree: <build>/experiments/gradnav beside <build>/tests/test_planning.
fs::path gradnav_binary() { return fs::read_symlink("/proc/self/exe").parent_path().parent_path() / "experiments" / "gradnav"; }

struct Run {
  int exit_code = -1;  // -1: killed by a signal
  std::string err;
};

Run run_plan(const TempDir& tmp, const std::string& args, const fs::path& out_csv = {}) {
  const fs::path err = tmp.dir / "stderr.txt";
  const fs::path out = out_csv.empty() ? tmp.dir / "traj.csv" : out_csv;
  const std::string cmd = gradnav_binary().string() + " plan " + args + " -o " + out.string() +
                          " > /dev/null 2> " + err.string();
  const int status = std::system(cmd.c_str());
  Run r;
  if (WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  std::ifstream f(err);
  std::stringstream ss;
  ss << f.rdbuf();
  r.err = ss.str();
  return r;
}

// Writes the corridor scene of planning_test_scenes.h (with `cloud` as its splat) and returns the YAML path.
std::string write_scene(const TempDir& tmp, const GaussianCloud& cloud, const SceneSpec& spec_in) {
  SceneSpec spec = spec_in;
  spec.splat_path = (tmp.dir / "scene.ply").string();
  write_ply(spec.splat_path, cloud);
  const std::string yaml = (tmp.dir / "scene.yaml").string();
  spec.save(yaml);
  return yaml;
}

void check_one_clear_line(const Run& r, const std::string& expected) {
  INFO("stderr: " << r.err);
  CHECK(r.exit_code == 2);
  CHECK(r.err.rfind("gradnav: ", 0) == 0);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  CHECK_THAT(r.err, Catch::Contains(expected));
}

}  // namespace

TEST_CASE("gradnav plan: a start inside an obstacle exits 2 with one line naming the start",
          "[planning][cli][failure]") {
  REQUIRE(fs::exists(gradnav_binary()));  // build the `gradnav` target with the tests
  TempDir tmp("plan_cli");
  GaussianCloud cloud = planning::test::corridor_cloud();
  cloud.add({1.0f, 0.0f, 1.0f}, {0.2f, 0.2f, 0.2f}, Eigen::Quaternionf::Identity(), 0.95f, {1, 0, 0});
  const std::string yaml = write_scene(tmp, cloud, planning::test::corridor_spec());
  const Run r = run_plan(tmp, "--scene " + yaml);
  check_one_clear_line(r, "start (1.000, 0.000, 1.000)");
  CHECK_THAT(r.err, Catch::Contains("inside an obstacle"));
  CHECK_FALSE(fs::exists(tmp.dir / "traj.csv"));
}

TEST_CASE("gradnav plan: an enclosed goal exits 2 with one line naming the goal", "[planning][cli][failure]") {
  REQUIRE(fs::exists(gradnav_binary()));
  TempDir tmp("plan_cli");
  GaussianCloud cloud = planning::test::corridor_cloud();
  planning::test::add_room(cloud, {7.4f, -0.6f, 0.4f}, {8.6f, 0.6f, 1.6f});  // a closed box around the goal
  SceneSpec spec = planning::test::corridor_spec();
  spec.goal_W = {8.0, 0.0, 1.0};
  const std::string yaml = write_scene(tmp, cloud, spec);
  const Run r = run_plan(tmp, "--scene " + yaml + " --iterations 600");
  check_one_clear_line(r, "to goal (8.000, 0.000, 1.000)");
  CHECK_THAT(r.err, Catch::Contains("no collision-free path") && Catch::Contains("enclosed"));
  CHECK_FALSE(fs::exists(tmp.dir / "traj.csv"));
}

TEST_CASE("gradnav plan: a missing or malformed scene exits 2 with one line naming the file or key",
          "[planning][cli][failure]") {
  REQUIRE(fs::exists(gradnav_binary()));
  TempDir tmp("plan_cli");
  const std::string missing = (tmp.dir / "nope.yaml").string();
  check_one_clear_line(run_plan(tmp, "--scene " + missing), missing);

  const std::string bad = (tmp.dir / "bad.yaml").string();
  std::ofstream(bad) << "splat: scene.ply\nbounds: {min: [0, 0, 0], max: [1, 1, 1]}\nstart: [0.5, 0.5]\n"
                        "goal: [0.5, 0.5, 0.5]\n";
  check_one_clear_line(run_plan(tmp, "--scene " + bad), "key 'start': expected 3 numbers, got 2");

  // A scene whose splat file is missing names the splat path.
  const std::string no_splat = (tmp.dir / "no_splat.yaml").string();
  std::ofstream(no_splat) << "splat: gone.ply\nbounds: {min: [0, 0, 0], max: [1, 1, 1]}\nstart: [0.5, 0.5, 0.5]\n"
                             "goal: [0.6, 0.5, 0.5]\n";
  check_one_clear_line(run_plan(tmp, "--scene " + no_splat), (tmp.dir / "gone.ply").string());
}

TEST_CASE("gradnav plan: an output name whose parameter YAML is the scene file is refused, the scene kept",
          "[planning][cli][failure]") {
  REQUIRE(fs::exists(gradnav_binary()));
  TempDir tmp("plan_cli");
  const std::string yaml = write_scene(tmp, planning::test::corridor_cloud(), planning::test::corridor_spec());
  // -o scene.csv would put its parameter YAML at scene.yaml, the scene itself.
  const Run r = run_plan(tmp, "--scene " + yaml, tmp.dir / "scene.csv");
  check_one_clear_line(r, "would overwrite the scene file");
  CHECK_NOTHROW(SceneSpec::load(yaml));
  CHECK_FALSE(fs::exists(tmp.dir / "scene.csv"));
}
