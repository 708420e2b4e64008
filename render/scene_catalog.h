// The catalogue of named scenes: what differs from one named scene to the next (route, gate, course kind, layout
// seed) is data, one YAML file per scene in render/scenes/ (index.yaml lists them in order); how a scene is built
// from it is code (scene_synth.h). Numbers are plain decimals (from reference §6), and yaml-cpp parses decimal
// text correctly rounded, so a value in a file is the same double as the same literal in C++.
//
// The folder is this checkout's render/scenes (compiled in), or $GRADNAV_SCENE_CATALOG when set (for a binary
// run away from its source tree). Every malformed file is a gradnav::Error naming the file and the key.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace gradnav {

// One named scene's recipe (render/scenes/<name>.yaml); world frame W, metres.
struct SceneRecipe {
  std::string name;          // the file's stem
  bool long_course = false;  // course: gate (distractors round a gate) | long (the gate, then obstacles)
  int layout_seed = 0;       // the prop layout; SynthOptions::seed varies it
  Eigen::Vector3d start_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d gate_W = Eigen::Vector3d::Zero();  // the gate's centre, also one of the waypoints
  std::vector<Eigen::Vector3d> waypoints_W;
  Eigen::Vector3d goal_W = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> keep_clear_W;  // kept clear like the route, not part of it (the planner's target)
};

// Reads one recipe file; the name is the file's stem.
SceneRecipe load_scene_recipe(const std::string& yaml_path);

// The catalogue folder (see above).
std::string scene_catalog_dir();

// The catalogue, read once per process: the recipes in index.yaml's order. Throws gradnav::Error naming the
// file at fault (also for a <name>.yaml missing from the index, so that no scene is silently left out).
const std::vector<SceneRecipe>& named_scenes();
std::vector<std::string> named_scene_names();
bool is_named_scene(const std::string& name);
// Throws gradnav::Error listing the valid names for an unknown one.
const SceneRecipe& named_scene(const std::string& name);

}  // namespace gradnav
