// The named-scene catalogue (render/scene_catalog.h, render/scenes/*.yaml): every listed scene loads, and a bad
// recipe is one gradnav::Error naming the file and the key.
#include <catch2/catch.hpp>

#include <stdlib.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "core/error.h"
#include "core/file_io.h"
#include "render/scene_catalog.h"
#include "tests/temp_dir.h"

namespace fs = std::filesystem;
using Catch::Contains;
using namespace gradnav;
using gradnav::test::TempDir;

namespace {

// gate_mid's recipe with `from` replaced by `to` (the first occurrence), loaded from a copy; the Error's message.
std::string recipe_error(const TempDir& tmp, const std::string& from, const std::string& to) {
  std::string text = read_text(scene_catalog_dir() + "/gate_mid.yaml");
  const std::size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  text.replace(at, from.size(), to);
  const std::string path = (tmp.dir / "gate_mid.yaml").string();
  std::ofstream(path) << text;
  try {
    load_scene_recipe(path);
  } catch (const Error& e) {
    const std::string msg = e.what();
    CHECK_THAT(msg, Contains(path));
    return msg;
  }
  return "";
}

}  // namespace

TEST_CASE("every scene of the catalogue loads, and every recipe file is listed", "[scene_catalog]") {
  const std::vector<std::string> names = named_scene_names();
  REQUIRE(names.size() == 18);
  CHECK(names.front() == "gate_left");  // index.yaml's order
  std::set<std::string> files;
  for (const auto& entry : fs::directory_iterator(scene_catalog_dir()))
    if (entry.path().extension() == ".yaml" && entry.path().filename() != "index.yaml")
      files.insert(entry.path().stem().string());
  CHECK(files == std::set<std::string>(names.begin(), names.end()));
  for (const std::string& name : names) {
    INFO(name);
    const SceneRecipe r = load_scene_recipe(scene_catalog_dir() + "/" + name + ".yaml");
    CHECK(r.name == name);
    CHECK(&named_scene(name) != nullptr);
    CHECK(named_scene(name).layout_seed == r.layout_seed);
    CHECK_FALSE(r.waypoints_W.empty());
    CHECK(r.long_course == (name.rfind("long_", 0) == 0));
  }
  // Each scene has a distractor layout of its own (the held-out gates' layouts are seen in no training scene).
  std::set<int> layouts;
  for (const std::string& name : names) layouts.insert(named_scene(name).layout_seed);
  CHECK(layouts.size() == names.size());
  // The numbers are the literals they were written as.
  const SceneRecipe& mid = named_scene("long_traj_mid");
  CHECK(mid.gate_W.y() == -0.1);
  CHECK(mid.waypoints_W[2].z() == 0.9);
  REQUIRE(mid.keep_clear_W.size() == 1);
  CHECK(mid.keep_clear_W[0].z() == 1.4);
  CHECK(named_scene("gate_mid").keep_clear_W.empty());
}

TEST_CASE("a bad recipe is an Error naming the file and the key", "[scene_catalog]") {
  TempDir tmp("scene_catalog");
  CHECK(recipe_error(tmp, "course: gate", "course: gate") == "");  // the unchanged copy loads
  CHECK_THAT(recipe_error(tmp, "waypoints:", "waypoint:"), Contains("unknown key 'waypoint'"));
  CHECK_THAT(recipe_error(tmp, "layout_seed: 12", "layout_seed: twelve"), Contains("key 'layout_seed'"));
  CHECK_THAT(recipe_error(tmp, "course: gate", "course: loop"),
             Contains("key 'course'") && Contains("expected 'gate' or 'long'"));
  CHECK_THAT(recipe_error(tmp, "goal: [8.0, 0.0, 1.3]", "goal: [8.0, 0.0]"),
             Contains("key 'goal'") && Contains("expected 3 numbers, got 2"));
  CHECK_THAT(recipe_error(tmp, "[[4.0, 0.0, 1.35], ", "[[4.0, 0.0, x], "), Contains("key 'waypoints[0][2]'"));
  CHECK_THAT(recipe_error(tmp, "start: [0, 0, 1.35]\n", ""), Contains("missing required key 'start'"));
}

TEST_CASE("unknown scene names list the catalogue, and GRADNAV_SCENE_CATALOG moves the folder", "[scene_catalog]") {
  CHECK_THROWS_WITH(named_scene("gate_centre"), Contains("gate_centre") && Contains("gate_heldout"));
  const std::string compiled = scene_catalog_dir();
  ::setenv("GRADNAV_SCENE_CATALOG", "/elsewhere/scenes", 1);
  CHECK(scene_catalog_dir() == "/elsewhere/scenes");
  ::unsetenv("GRADNAV_SCENE_CATALOG");
  CHECK(scene_catalog_dir() == compiled);
}
