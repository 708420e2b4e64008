// learn/ baselines: BPTT (critic-free, whole-episode horizon) and PPO (simulator gradients off). PPO must solve a
// small state-only point task; BPTT must improve the hover task's return; the PPO ratio must be the exact
// tanh-Gaussian likelihood ratio.
#include "tests/sim/torch_catch.h"

#include <cmath>

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include "core/error.h"
#include "learn/bptt.h"
#include "learn/hover_env.h"
#include "learn/ppo.h"
#include "tests/learn/curve_stats.h"

using namespace gradnav;
using namespace gradnav::learn;

namespace {

using gradnav::learn::test::mean_over;

// A 2-D point that must reach and stay at the origin: p <- p + 0.1 a[:, :2] (a in [-1, 1]^4, the last two
// components ignored), reward 1 - |p|, terminated when |p| > 3, episodes of `length` steps, starts uniform in
// [-1.5, 1.5]^2. obs = privileged = p. A random policy's return is about length * (1 - 1.1); flying straight to the
// origin earns about length * 0.9.
class PointEnv : public TrainEnv {
 public:
  PointEnv(int n, int length, std::uint64_t seed) : n_(n), length_(length), steps_(n, 0), returns_(n, 0.0) {
    gen_ = at::make_generator<at::CPUGeneratorImpl>(seed);
    reset();
  }
  int num_envs() const override { return n_; }
  int64_t obs_dim() const override { return 2; }
  int64_t privileged_dim() const override { return 2; }
  sim::Observation reset() override {
    p_ = fresh();
    std::fill(steps_.begin(), steps_.end(), 0);
    std::fill(returns_.begin(), returns_.end(), 0.0);
    return observe();
  }
  sim::StepResult step(const at::Tensor& action) override {
    p_ = p_ + 0.1 * action.slice(1, 0, 2).to(at::kFloat);
    const at::Tensor dist = (p_.pow(2).sum(1) + 1e-9).sqrt();
    sim::StepResult r;
    r.reward = 1.0 - dist;
    r.final = observe();
    r.terminated = dist.detach() > 3.0;
    std::vector<uint8_t> trunc(n_, 0), done(n_, 0);
    const at::Tensor term = r.terminated.to(at::kByte).contiguous();
    const at::Tensor rew = r.reward.detach().to(at::kDouble).contiguous();
    const at::Tensor d = dist.detach().to(at::kDouble).contiguous();
    for (int i = 0; i < n_; ++i) {
      ++steps_[i];
      returns_[i] += rew.data_ptr<double>()[i];
      const bool t = term.data_ptr<uint8_t>()[i] != 0;
      trunc[i] = !t && steps_[i] >= length_;
      done[i] = t || trunc[i];
      if (done[i]) {
        sim::EpisodeSummary s;
        s.env = i;
        s.length = steps_[i];
        s.episode_return = returns_[i];
        s.success = !t && d.data_ptr<double>()[i] < 0.2;
        r.finished.push_back(s);
        steps_[i] = 0;
        returns_[i] = 0.0;
      }
    }
    r.truncated = at::from_blob(trunc.data(), {n_}, at::kByte).to(at::kBool);
    const at::Tensor done_t = at::from_blob(done.data(), {n_}, at::kByte).to(at::kBool);
    if (!r.finished.empty()) p_ = at::where(done_t.unsqueeze(1), fresh(), p_);
    r.next = observe();
    return r;
  }
  void detach() override { p_ = p_.detach(); obs_.obs = p_; obs_.privileged = p_; }
  const sim::Observation& observation() const override { return obs_; }

 private:
  at::Tensor fresh() { return 3.0 * (at::rand({n_, 2}, gen_) - 0.5); }
  const sim::Observation& observe() {
    obs_.obs = p_;
    obs_.privileged = p_;
    return obs_;
  }
  int n_, length_;
  at::Generator gen_;
  at::Tensor p_;
  sim::Observation obs_;
  std::vector<int> steps_;
  std::vector<double> returns_;
};

PpoConfig point_ppo_config() {
  return PpoConfig::parse(R"(
task: hover            # state only: no visual backbone
seed: 4
num_threads: 1
max_epochs: 60
horizon: 32
gamma: 0.99
lambda: 0.95
lpf: 1.0
actor: {units: [64, 64], lr: 3.0e-3, log_std_init: -0.5}
critic: {units: [64, 64], lr: 3.0e-3}
cenet: {enabled: false, encoder_units: [16], decoder_units: [16], latent: 2}
optim: {lr_schedule: constant, weight_decay: 0.0}
ppo: {clip: 0.1, entropy_coef: 1.0e-3, epochs: 5, minibatches: 4}
)", "point_ppo.yaml");
}

}  // namespace

TEST_CASE("PPO config: the ppo section is read and checked; the rest is a TrainConfig", "[learn][ppo]") {
  const PpoConfig c = point_ppo_config();
  CHECK(c.clip == Approx(0.1));
  CHECK(c.entropy_coef == Approx(1e-3));
  CHECK(c.epochs == 5);
  CHECK(c.train.horizon == 32);
  CHECK(c.train.actor_units == std::vector<int64_t>{64, 64});
  CHECK_THROWS_AS(PpoConfig::parse("ppo: {clipp: 0.2}\n", "bad.yaml"), gradnav::Error);
  CHECK_THROWS_WITH(PpoConfig::parse("ppo: {clip: 3.0}\n", "bad.yaml"), Catch::Contains("ppo.clip"));
  CHECK_THROWS_AS(PpoConfig::parse("horizonn: 3\n", "bad.yaml"), gradnav::Error);
}

TEST_CASE("PPO log-prob: the Gaussian density of the pre-squash sample, so the ratio is the tanh policy's",
          "[learn][ppo]") {
  PointEnv env(4, 10, 1);
  PpoTrainer ppo(point_ppo_config(), env);
  torch::manual_seed(0);
  const torch::Tensor x = torch::randn({6, 2 + 2 + 24}), u = torch::randn({6, 4});  // [o, z, e] normalized
  Actor actor = ppo.agent().actor;
  const torch::Tensor mu = actor->mean(x).detach();
  const torch::Tensor sd = torch::exp(actor->log_std.detach());
  const torch::Tensor want = (-0.5 * ((u - mu) / sd).pow(2) - torch::log(sd) - 0.5 * std::log(2 * M_PI)).sum(1);
  CHECK(torch::allclose(ppo.log_prob(x, u).detach(), want, 1e-5, 1e-5));
  // log pi(tanh u) = log N(u) - sum log(1 - tanh^2 u): the Jacobian term is the same for old and new parameters.
}

TEST_CASE("PPO solves the 2-D point task with simulator gradients off", "[learn][ppo][slow]") {
  PointEnv env(32, 40, 7);
  PpoConfig cfg = point_ppo_config();
  PpoTrainer ppo(cfg, env);
  std::vector<double> rew;
  double kl = 0;
  for (int it = 0; it < cfg.train.max_epochs; ++it) {
    const PpoStats s = ppo.train_iteration();
    rew.push_back(s.base.mean_step_reward);
    kl = s.approx_kl;
    REQUIRE(std::isfinite(s.base.actor_loss));
  }
  const double first = mean_over(rew, 0, 3), last = mean_over(rew, cfg.train.max_epochs - 5, cfg.train.max_epochs);
  INFO("mean reward per step: first 3 iterations " << first << ", last 5 " << last << "; approx KL " << kl);
  CHECK(last > first + 0.3);
  CHECK(last > 0.55);  // near the origin on average (random: about -0.1)
  // Clipping keeps each iteration's policy change small.
  CHECK(std::abs(kl) < 0.1);
}

TEST_CASE("BPTT improves the return on the hover task (critic-free, horizon = episode length)", "[learn][bptt][slow]") {
  TrainConfig cfg = TrainConfig::parse(R"(
task: hover
seed: 3
num_threads: 1
max_epochs: 40
horizon: 50
actor: {units: [64, 64], lr: 2.0e-3}
cenet: {encoder_units: [64], decoder_units: [32], latent: 4, lr: 1.0e-3}
optim: {lr_schedule: constant}
hover: {num_envs: 32, episode_length: 50, seed: 5}
)", "bptt_test.yaml");
  HoverEnv env(cfg.hover);
  BpttTrainer bptt(cfg, env);
  CHECK(bptt.samples_per_epoch() == 50 * 32);
  std::vector<double> rew;
  for (int e = 0; e < cfg.max_epochs; ++e) {
    const EpochStats s = bptt.train_epoch();
    rew.push_back(s.mean_step_reward);
    CHECK(s.critic_loss == 0.0);
  }
  const double first = mean_over(rew, 0, 3), last = mean_over(rew, cfg.max_epochs - 3, cfg.max_epochs);
  INFO("mean reward per step: first 3 epochs " << first << ", last 3 " << last);
  CHECK(last > first + 0.3);
}

TEST_CASE("paper-scale configs follow the paper's hyper-parameter table (BPTT and PPO columns)", "[learn]") {
  const std::string dir = std::string(GRADNAV_TEST_DATA_DIR) + "/../../experiments/configs/";
  const TrainConfig bptt = TrainConfig::load(dir + "bptt.yaml");
  CHECK(bptt.env.num_envs == 32);
  CHECK(bptt.horizon == 600);
  CHECK(bptt.horizon == bptt.env.episode_length);  // the whole episode
  CHECK(bptt.gamma == Approx(0.99));
  CHECK(bptt.actor_lr == Approx(1e-4));
  CHECK(bptt.cenet_lr == Approx(5e-4));
  CHECK(bptt.env.scene == "long_traj_mid");
  const PpoConfig ppo = PpoConfig::load(dir + "ppo.yaml");
  CHECK(ppo.train.env.num_envs == 128);
  CHECK(ppo.train.horizon == 32);
  CHECK(ppo.train.env.episode_length == 600);
  CHECK(ppo.clip == Approx(0.1));
  CHECK(ppo.train.lambda == Approx(0.95));
  CHECK(ppo.entropy_coef == Approx(1e-3));
  CHECK(ppo.train.actor_lr == Approx(1e-4));
  CHECK(ppo.train.critic_lr == Approx(1e-4));
  CHECK(ppo.train.cenet_lr == Approx(5e-4));
}
