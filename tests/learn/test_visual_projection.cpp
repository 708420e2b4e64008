// visual.train_projection: SHAC's actor gradient reaches the visual encoder's 512 -> 24 projection (and only it);
// with the default (false) the whole visual pathway stays the frozen random one of the authors' code.
// visual.aux_waypoint: a supervised loss (next waypoint in B from the image) trains the projection, and with
// aux_backbone the conv backbone too; the trained backbone travels in the checkpoint.
#include "tests/sim/torch_catch.h"

#include <cmath>
#include <memory>
#include <vector>

#include <torch/torch.h>

#include "learn/agent.h"
#include "learn/shac.h"
#include "learn/train_config.h"
#include "learn/train_env.h"
#include "sim/nav_env.h"
#include "tests/sim/nav_test_scene.h"
#include "tests/temp_dir.h"

using namespace gradnav;
using namespace gradnav::learn;

namespace {

// 4 drones in the tests' coarse long_traj_mid, horizon 8, small networks: a few seconds per epoch on one core.
TrainConfig tiny_nav_config(bool train_projection) {
  TrainConfig c = TrainConfig::parse(R"(
seed: 3
num_threads: 1
horizon: 8
actor: {units: [64, 64], lr: 1.0e-3}
critic: {units: [64, 64], lr: 1.0e-3, iterations: 1, num_batch: 1}
cenet: {encoder_units: [32], decoder_units: [32]}
visual: {backbone: small_cnn}
env: {num_envs: 4, episode_length: 40, num_threads: 1}
)", "tiny_nav.yaml");
  c.train_projection = train_projection;
  return c;
}

struct Snapshot {
  torch::Tensor fc_weight, conv_weight;
};
Snapshot snapshot(const Agent& p) {
  return {p.visual->fc->weight.detach().clone(), p.visual->features->parameters().front().detach().clone()};
}

}  // namespace

TEST_CASE("visual.train_projection: the projection learns with the actor, the backbone stays frozen", "[learn]") {
  for (const bool train : {true, false}) {
    const TrainConfig cfg = tiny_nav_config(train);
    const SynthScene& scene = test::coarse_long_traj_mid();
    NavEnvAdapter env(std::make_unique<sim::NavEnv>(cfg.env, scene.spec, scene.cloud));
    ShacTrainer trainer(cfg, env);
    const Snapshot before = snapshot(trainer.agent());
    for (int e = 0; e < 2; ++e) {
      const EpochStats st = trainer.train_epoch();
      REQUIRE_FALSE(st.skipped);
    }
    const Snapshot after = snapshot(trainer.agent());
    INFO("train_projection " << train);
    CHECK(torch::equal(before.conv_weight, after.conv_weight));
    CHECK(torch::equal(before.fc_weight, after.fc_weight) != train);
  }
}

TEST_CASE("visual.aux_waypoint trains the projection; aux_backbone trains the backbone, and the checkpoint keeps it",
          "[learn]") {
  for (const bool backbone : {false, true}) {
    INFO("aux_backbone " << backbone);
    TrainConfig cfg = tiny_nav_config(false);
    cfg.aux_waypoint = 1.0;
    cfg.aux_samples = 2;
    cfg.aux_iterations = 2;
    cfg.aux_backbone = backbone;
    const SynthScene& scene = test::coarse_long_traj_mid();
    NavEnvAdapter env(std::make_unique<sim::NavEnv>(cfg.env, scene.spec, scene.cloud));
    ShacTrainer trainer(cfg, env);
    const Snapshot before = snapshot(trainer.agent());
    std::vector<double> losses;
    for (int e = 0; e < 6; ++e) {
      const EpochStats st = trainer.train_epoch();
      REQUIRE_FALSE(st.skipped);
      REQUIRE(std::isfinite(st.aux_loss));
      losses.push_back(st.aux_loss);
    }
    CHECK(losses.front() > 0);
    const Snapshot after = snapshot(trainer.agent());
    CHECK_FALSE(torch::equal(before.fc_weight, after.fc_weight));
    CHECK(torch::equal(before.conv_weight, after.conv_weight) != backbone);

    // A fresh agent from the checkpoint has the trained backbone and projection, not the random ones.
    const test::TempDir tmp("aux_backbone");
    trainer.save(tmp.path("last.pt"));
    Agent loaded(cfg, env.obs_dim());
    loaded.load_weights(tmp.path("last.pt"));
    const Snapshot reloaded = snapshot(loaded);
    CHECK(torch::equal(reloaded.conv_weight, after.conv_weight));
    CHECK(torch::equal(reloaded.fc_weight, after.fc_weight));
  }
}

TEST_CASE("visual.aux_backbone without the auxiliary loss is refused, naming both keys", "[learn]") {
  CHECK_THROWS_WITH(TrainConfig::parse("visual: {aux_backbone: true}\n", "bad.yaml"),
                    Catch::Contains("aux_backbone") && Catch::Contains("aux_waypoint"));
}
