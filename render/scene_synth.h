// Procedural scene synthesis: an indoor room (~16 m x 6 m x 3 m) with textured floor, walls and ceiling, a
// square gate, and distractor objects or unstructured obstacles, as a GaussianCloud plus its SceneSpec.
// Deterministic from the seed. Writes standard PLY scenes, so they open in common splat viewers.
//
// Named scenes (paper Sec. IV-C; coordinates from reference §6, training frame = W), one recipe file each in
// render/scenes/ (scene_catalog.h):
//   gate_left, gate_mid, gate_right   gate at y ~ +1, 0, -1.2 m (x ~ 6 m), each with its own distractors
//   gate_y_m105 ... gate_y_p135       ten more training placements of the curriculum between those (the name
//                                     says y: m105 = -1.05 m, p030 = +0.30 m), each with its own distractors
//   gate_heldout, gate_between        gate at y = +0.5 m, -0.65 m (x = 6 m; between trained positions) and
//   gate_outside                      y = +1.8 m (outside them), each with a distractor layout of its own: never
//                                     trained on by the curriculum, its generalization tests
//   long_traj_mid, long_traj_right    the gate followed by unstructured obstacles along a ~20 m course with
//                                     four waypoints
// Room interior x in [-2, 14], y in [-3, 3], z in [0, 3] m; SceneSpec::bounds_W (the flyable box) is
// x in [-1.5, 13.5], y in [-2.5, 2.5], z in [0.3, 2.7]. Gate: clear opening 1.1 m, bars 0.15 m, normal +x, its
// centre = the gate waypoint. Guarantees at the default size and above (tests/render/test_scene_synth.cpp):
// every route point (start, waypoints, goal) is >= 0.5 m from every Gaussian's 3-sigma ellipsoid; distractors
// are >= 0.6 m (long courses' obstacles >= 0.5 m) from the straight route segments. The layout depends on the
// seed only; target_gaussians changes the surface density. Details and figures: docs/scenes/README.md.
#pragma once

#include <string>
#include <vector>

#include "render/gaussian_cloud.h"
#include "render/scene.h"
#include "render/scene_catalog.h"

namespace gradnav {

struct SynthOptions {
  int seed = 1;
  // Approximate total number of Gaussians (within a few %); the default gives tens of thousands. Up to ~1M for
  // scaling tests; [1000, 5000000] accepted, else gradnav::Error.
  int target_gaussians = 25000;
  int sh_degree = 0;  // degree of the written SH (higher coefficients are small view-dependent variation)
};

struct SynthScene {
  SceneSpec spec;
  GaussianCloud cloud;
};

// A named scene of the catalogue; throws gradnav::Error listing the valid names for an unknown one.
SynthScene synthesize_scene(const std::string& name, const SynthOptions& options = {});
// Writes <dir>/<name>.ply and <dir>/<name>.yaml; returns the YAML path.
std::string write_scene(const SynthScene& scene, const std::string& dir);

// Resolves --scene arguments: a path to a scene YAML, or a named scene, which is synthesized into
// `cache_dir` (default: $GRADNAV_SCENE_DIR or ./scenes) on first use. Returns the YAML path.
std::string resolve_scene(const std::string& name_or_yaml, const std::string& cache_dir = "");

}  // namespace gradnav
