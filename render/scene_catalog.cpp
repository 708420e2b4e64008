#include "render/scene_catalog.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <set>

#include "core/error.h"
#include "core/yaml_reader.h"

namespace gradnav {

namespace fs = std::filesystem;

SceneRecipe load_scene_recipe(const std::string& yaml_path) {
  const yaml::Reader root = yaml::reader(yaml_path);
  root.check_keys({"course", "layout_seed", "start", "gate", "waypoints", "goal", "keep_clear"});
  SceneRecipe r;
  r.name = fs::path(yaml_path).stem().string();
  const yaml::Reader course = root.child("course");
  const std::string kind = course.as_string();
  if (kind != "gate" && kind != "long") course.fail("expected 'gate' or 'long', got '" + kind + "'");
  r.long_course = kind == "long";
  r.layout_seed = root.child("layout_seed").as_int_in(0, 1000000);
  r.start_W = root.child("start").as_vec3();
  r.gate_W = root.child("gate").as_vec3();
  r.waypoints_W = root.child("waypoints").as_vec3_list();
  if (r.waypoints_W.empty()) root.child("waypoints").fail("expected at least one waypoint");
  r.goal_W = root.child("goal").as_vec3();
  if (root.has("keep_clear")) r.keep_clear_W = root.child("keep_clear").as_vec3_list();
  return r;
}

std::string scene_catalog_dir() {
  const char* env = std::getenv("GRADNAV_SCENE_CATALOG");
  return (env && *env) ? env : GRADNAV_SCENE_CATALOG_DIR;
}

namespace {

std::vector<SceneRecipe> load_catalog() {
  const fs::path dir = scene_catalog_dir();
  const std::string index_path = (dir / "index.yaml").string();
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw Error(dir.string() +
                ": scene catalogue folder not found (set GRADNAV_SCENE_CATALOG to the source tree's render/scenes)");
  const yaml::Reader index = yaml::reader(index_path);
  index.check_keys({"scenes"});
  const yaml::Reader list = index.child("scenes");
  if (!list.node.IsSequence() || list.node.size() == 0) list.fail("expected a list of scene names");
  std::vector<SceneRecipe> out;
  std::set<std::string> listed;
  for (std::size_t i = 0; i < list.node.size(); ++i) {
    const yaml::Reader item{list.node[i], list.file, list.path + "[" + std::to_string(i) + "]"};
    const std::string name = item.as_string();
    if (!listed.insert(name).second) item.fail("scene '" + name + "' is listed twice");
    out.push_back(load_scene_recipe((dir / (name + ".yaml")).string()));
  }
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const fs::path& p = entry.path();
    if (p.extension() == ".yaml" && p.filename() != "index.yaml" && !listed.count(p.stem().string()))
      throw Error(p.string() + ": not listed in " + index_path);
  }
  if (ec) throw Error(dir.string() + ": cannot list the scene catalogue: " + ec.message());
  return out;
}

}  // namespace

const std::vector<SceneRecipe>& named_scenes() {
  static const std::vector<SceneRecipe> catalog = load_catalog();
  return catalog;
}

std::vector<std::string> named_scene_names() {
  std::vector<std::string> names;
  for (const auto& s : named_scenes()) names.push_back(s.name);
  return names;
}

bool is_named_scene(const std::string& name) {
  const auto& all = named_scenes();
  return std::any_of(all.begin(), all.end(), [&](const SceneRecipe& s) { return s.name == name; });
}

const SceneRecipe& named_scene(const std::string& name) {
  for (const auto& s : named_scenes())
    if (name == s.name) return s;
  std::string list;
  for (const auto& s : named_scenes()) list += std::string(list.empty() ? "" : ", ") + s.name;
  throw Error("unknown scene '" + name + "': the named scenes are " + list +
              " (or give the path of a scene .yaml file)");
}

}  // namespace gradnav
