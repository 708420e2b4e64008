// SHAC on the navigation task (learn/shac.h through learn::NavEnvAdapter and sim::NavEnv), at toy size: a run
// resumed from a checkpoint repeats the uninterrupted run bit for bit (the env state is in the checkpoint), and
// diverged environments are reset, counted and survived.
#include "tests/sim/torch_catch.h"

#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>

#include <torch/torch.h>

#include "learn/shac.h"
#include "learn/train_config.h"
#include "learn/train_env.h"
#include "render/scene_synth.h"
#include "tests/sim/nav_test_scene.h"
#include "sim/nav_env.h"

using namespace gradnav;
using namespace gradnav::learn;

namespace {

// 4 envs, 32 x 18 images, 10-step episodes (resets inside the run), every env RNG on (starts, domain
// randomization, actuator and observation noise), small networks.
TrainConfig nav_config() {
  return TrainConfig::parse(R"(
task: nav
seed: 4
num_threads: 1
max_epochs: 4
horizon: 6
actor: {units: [32], lr: 1e-3}
critic: {units: [32], iterations: 2, num_batch: 2}
cenet: {encoder_units: [32], decoder_units: [32], latent: 4, history: 3}
visual: {backbone: small_cnn, embedding: 8}
env:
  num_envs: 4
  episode_length: 10
  num_threads: 1
  seed: 7
  render: {width: 32, height: 18}
  reference: {source: route}
  start: {velocity_range: 0.3}
)",
                            "nav_test.yaml");
}

std::unique_ptr<NavEnvAdapter> make_nav(const TrainConfig& c) {
  return std::make_unique<NavEnvAdapter>(std::make_unique<sim::NavEnv>(c.env, test::coarse_long_traj_mid().spec, test::coarse_long_traj_mid().cloud));
}

std::vector<torch::Tensor> all_params(ShacTrainer& t) {
  std::vector<torch::Tensor> out;
  const Agent& p = t.agent();
  for (auto& x : p.actor->parameters()) out.push_back(x.detach().clone());
  for (auto& x : p.cenet->parameters()) out.push_back(x.detach().clone());
  out.push_back(p.obs_rms->mean.clone());
  out.push_back(p.obs_rms->var.clone());
  return out;
}

bool bitwise_equal(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].defined() != b[i].defined() || (a[i].defined() && !torch::equal(a[i], b[i]))) return false;
  return true;
}

// Same number, NaN included (mean_return is NaN before the first finished episode).
bool same(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

std::string temp_path(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / "gradnav_test_nav_training";
  std::filesystem::create_directories(d);
  return (d / name).string();
}

}  // namespace

TEST_CASE("nav training resumed from a checkpoint repeats the uninterrupted run bit for bit", "[learn][nav][resume]") {
  const TrainConfig cfg = nav_config();
  auto env_a = make_nav(cfg);
  ShacTrainer a(cfg, *env_a);
  std::vector<EpochStats> sa;
  for (int e = 0; e < 4; ++e) sa.push_back(a.train_epoch());
  REQUIRE(sa.back().episodes > 0);  // episodes ended (and envs reset) after the checkpoint

  auto env_b = make_nav(cfg);
  ShacTrainer b(cfg, *env_b);
  b.train_epoch();
  b.train_epoch();
  const std::string path = temp_path("ckpt.pt");
  b.save(path);

  auto env_c = make_nav(cfg);  // a fresh env: its own resets at construction are overwritten by the load
  ShacTrainer c(cfg, *env_c);
  c.load(path);
  CHECK(c.env_state_restored());
  CHECK(c.epoch() == 2);
  for (int e = 2; e < 4; ++e) {
    const EpochStats s = c.train_epoch();
    INFO("epoch " << s.epoch);
    CHECK(s.actor_loss == sa[e].actor_loss);
    CHECK(s.critic_loss == sa[e].critic_loss);
    CHECK(s.cenet_loss == sa[e].cenet_loss);
    CHECK(s.grad_norm == sa[e].grad_norm);
    CHECK(s.mean_step_reward == sa[e].mean_step_reward);
    CHECK(same(s.mean_return, sa[e].mean_return));
    CHECK(s.episodes == sa[e].episodes);
  }
  CHECK(bitwise_equal(all_params(a), all_params(c)));
  CHECK(bitwise_equal(env_a->state_tensors(), env_c->state_tensors()));

  // A checkpoint from an env of another shape still loads the networks; the envs then start afresh.
  TrainConfig more = cfg;
  more.env.num_envs = 5;
  auto env_d = make_nav(more);
  ShacTrainer d(more, *env_d);
  d.load(path);
  CHECK_FALSE(d.env_state_restored());
  CHECK(std::isfinite(d.train_epoch().actor_loss));
  std::filesystem::remove(path);
}

TEST_CASE("diverged envs are reset and counted, NaN rewards counted, and training goes on", "[learn][nav][faults]") {
  // Wraps the nav env; before its 3rd step, env 1's position becomes NaN and env 2 flies at 40 m/s (over
  // termination.max_speed = 20), keeping the other rows' autograd history.
  struct Diverging : TrainEnv {
    std::unique_ptr<NavEnvAdapter> inner;
    int calls = 0;
    explicit Diverging(std::unique_ptr<NavEnvAdapter> e) : inner(std::move(e)) {}
    int num_envs() const override { return inner->num_envs(); }
    int64_t obs_dim() const override { return inner->obs_dim(); }
    int64_t privileged_dim() const override { return inner->privileged_dim(); }
    sim::Observation reset() override { return inner->reset(); }
    sim::StepResult step(const at::Tensor& a) override {
      if (++calls == 3) {
        sim::NavEnv& env = *inner->nav();
        sim::QuadState s = env.state();
        const torch::Tensor row = torch::arange(env.num_envs()).unsqueeze(1);
        s.p_W = torch::where(row == 1, std::numeric_limits<float>::quiet_NaN(), s.p_W);
        s.v_W = torch::where(row == 2, torch::tensor({40.0f, 0.0f, 0.0f}), s.v_W);
        env.set_state(s);
      }
      return inner->step(a);
    }
    void detach() override { inner->detach(); }
    const sim::Observation& observation() const override { return inner->observation(); }
    std::vector<at::Tensor> state_tensors() const override { return inner->state_tensors(); }
    bool load_state_tensors(const std::vector<at::Tensor>& t) override { return inner->load_state_tensors(t); }
    sim::NavEnv* nav() override { return inner->nav(); }
  };
  const TrainConfig cfg = nav_config();
  Diverging env(make_nav(cfg));
  ShacTrainer trainer(cfg, env);
  const EpochStats s1 = trainer.train_epoch();
  CHECK(s1.diverged == 2);
  CHECK(s1.diverged_nonfinite == 1);
  CHECK(s1.diverged_speed == 1);
  CHECK(s1.diverged_total == 2);
  CHECK(s1.nonfinite_rewards == 1);  // env 1's NaN reward, replaced by 0 by the env
  CHECK(s1.episodes == 2);
  INFO("epoch 1 actor update skipped by the NaN guard: " << s1.skipped);
  // Both were reset: finite again, back near the start, episode counters restarted.
  const sim::NavEnv& nav = *env.nav();
  CHECK(torch::isfinite(nav.state().p_W).all().item<bool>());
  CHECK(nav.episode_steps()[1] == cfg.horizon - 3);
  CHECK(nav.episode_steps()[2] == cfg.horizon - 3);
  CHECK((nav.state().v_W[2].norm().item<double>()) < cfg.env.termination.max_speed);

  const EpochStats s2 = trainer.train_epoch();
  CHECK(s2.diverged == 0);
  CHECK(s2.diverged_total == 2);
  CHECK(s2.nonfinite_rewards == 0);
  CHECK(s2.nonfinite_rewards_total == 1);
  CHECK_FALSE(s2.skipped);
  CHECK(std::isfinite(s2.actor_loss));
  CHECK(std::isfinite(s2.critic_loss));

  // The totals survive a checkpoint.
  const std::string path = temp_path("faults.pt");
  trainer.save(path);
  auto env2 = make_nav(cfg);
  ShacTrainer resumed(cfg, *env2);
  resumed.load(path);
  const EpochStats s3 = resumed.train_epoch();
  CHECK(s3.diverged_total == 2);
  CHECK(s3.nonfinite_rewards_total == 1);
  std::filesystem::remove(path);
}
