// The small scene the navigation-env tests share (tests/sim and tests/learn): a coarse long_traj_mid, synthesized
// once per test process in memory (12k Gaussians: fast to render). Build envs with NavEnv(config, spec, cloud).
#pragma once

#include "render/scene_synth.h"

namespace gradnav::test {

inline const SynthScene& coarse_long_traj_mid() {
  static const SynthScene scene = [] {
    SynthOptions o;
    o.seed = 1;
    o.target_gaussians = 12000;
    return synthesize_scene("long_traj_mid", o);
  }();
  return scene;
}

}  // namespace gradnav::test
