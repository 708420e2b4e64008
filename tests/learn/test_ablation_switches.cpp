// The ablation switches of the experiment config (learn/train_config.h, learn/policy_inputs.h) and the curriculum's
// env switch (ShacTrainer::set_env): what the actor and CENet see, in the training rollout, in the deterministic
// policy step and in the exported TorchScript policy.
#include "tests/sim/torch_catch.h"

#include <filesystem>

#include <torch/script.h>
#include <torch/torch.h>

#include "core/error.h"
#include "learn/hover_env.h"
#include "learn/networks.h"
#include "learn/policy_inputs.h"
#include "learn/shac.h"
#include "learn/train_config.h"
#include "sim/nav_env.h"

using namespace gradnav;
using namespace gradnav::learn;
namespace L = gradnav::sim::obs_layout;

namespace {

constexpr int64_t kH = 36, kW = 64;
constexpr float kVelocity = 3.0f, kDepth = 5.0f;

// A navigation-shaped env without a scene: o_t [N, 16] with a constant velocity, s_t [N, 46], a black RGB image and a
// constant depth; reward -|a|^2 (differentiable), episodes never end. Fast, and every input is known.
struct ImageEnv : TrainEnv {
  int n;
  sim::Observation cur;
  int resets = 0, steps = 0;
  explicit ImageEnv(int n_) : n(n_) { cur = make(); }
  sim::Observation make() const {
    sim::Observation o;
    o.obs = torch::rand({n, sim::kObsDim});
    o.obs.slice(1, L::kVelocity, L::kVelocity + 3).fill_(kVelocity);
    o.privileged = torch::zeros({n, sim::kPrivilegedDim});
    o.rgb = torch::zeros({n, kH, kW, 3});
    o.depth = torch::full({n, kH, kW}, kDepth);
    return o;
  }
  int num_envs() const override { return n; }
  int64_t obs_dim() const override { return sim::kObsDim; }
  int64_t privileged_dim() const override { return sim::kPrivilegedDim; }
  sim::Observation reset() override {
    ++resets;
    cur = make();
    return cur;
  }
  sim::StepResult step(const at::Tensor& a) override {
    ++steps;
    sim::StepResult r;
    cur = make();
    r.next = r.final = cur;
    r.reward = -a.pow(2).sum(1);
    r.terminated = torch::zeros({n}, torch::kBool);
    r.truncated = torch::zeros({n}, torch::kBool);
    return r;
  }
  void detach() override {}
  const sim::Observation& observation() const override { return cur; }
};

// Small networks; `extra` adds keys (a section it names replaces the default one: YAML keeps a duplicate key's
// first value).
TrainConfig nav_config(const std::string& extra) {
  std::string text = "seed: 2\nnum_threads: 1\nmax_epochs: 10\nhorizon: 4\n"
                     "critic: {units: [32, 32], iterations: 1, num_batch: 1}\n" + extra + "\n";
  if (extra.find("actor:") == std::string::npos) text += "actor: {units: [32, 32]}\n";
  if (extra.find("cenet:") == std::string::npos) text += "cenet: {encoder_units: [32], decoder_units: [16]}\n";
  return TrainConfig::parse(text, "switch_test.yaml");
}

// The actor-input normalizer's running mean: [o (16), z (16), e (24)] averaged over every step of the rollout.
torch::Tensor rollout_mean(ShacTrainer& t) { return t.agent().obs_rms->mean.to(torch::kFloat); }

}  // namespace

TEST_CASE("config: visual.input and observation.velocity are read and checked", "[learn][ablation]") {
  const TrainConfig d = TrainConfig::parse("", "x.yaml");
  CHECK(d.visual_input == "rgb");
  CHECK(d.obs_velocity);
  CHECK(d.policy_inputs().velocity);
  CHECK_FALSE(d.policy_inputs().depth_image);
  const TrainConfig c =
      TrainConfig::parse("visual: {input: depth}\nobservation: {velocity: false}\nenv: {render: {depth_max: 8}}", "x");
  CHECK(c.visual_input == "depth");
  CHECK_FALSE(c.obs_velocity);
  const PolicyInputs in = c.policy_inputs();
  CHECK(in.depth_image);
  CHECK_FALSE(in.velocity);
  CHECK(in.velocity_col == L::kVelocity);
  CHECK(in.depth_max == 8.0);
  CHECK(TrainConfig::parse("task: hover\nobservation: {velocity: false}", "x").policy_inputs().velocity_col ==
        HoverEnv::kVelocityCol);
  CHECK_THROWS_WITH(TrainConfig::parse("visual: {input: rgbd}", "x.yaml"), Catch::Contains("visual.input"));
  CHECK_THROWS_WITH(TrainConfig::parse("observation: {velocity: false, position: true}", "x.yaml"),
                    Catch::Contains("position"));
  CHECK_THROWS_WITH(TrainConfig::parse("observation: {velocity: 3}", "x.yaml"), Catch::Contains("velocity"));
}

TEST_CASE("policy inputs: velocity columns zeroed with gradients kept elsewhere; depth as a 3-channel image",
          "[learn][ablation]") {
  PolicyInputs in;
  in.velocity = false;
  const torch::Tensor obs = torch::randn({3, 16}).requires_grad_(true);
  const torch::Tensor o = in.obs(obs);
  CHECK(o.slice(1, L::kVelocity, L::kVelocity + 3).abs().max().item<float>() == 0.0f);
  CHECK(torch::equal(o.slice(1, 0, L::kVelocity), obs.slice(1, 0, L::kVelocity).detach()));
  CHECK(torch::equal(o.slice(1, L::kVelocity + 3), obs.slice(1, L::kVelocity + 3).detach()));
  o.sum().backward();
  CHECK(obs.grad().slice(1, 0, L::kVelocity).min().item<float>() == 1.0f);
  CHECK(obs.grad().slice(1, L::kVelocity, L::kVelocity + 3).abs().max().item<float>() == 0.0f);

  sim::Observation ob;
  ob.obs = torch::zeros({2, 16});
  ob.rgb = torch::rand({2, 4, 5, 3});
  ob.depth = torch::tensor({0.0f, 2.5f, 10.0f, 40.0f}).repeat({2, 5, 1}).permute({0, 2, 1}).contiguous();  // [2,4,5]
  CHECK(torch::equal(in.image(ob), ob.rgb));  // rgb by default
  in.depth_image = true;
  in.depth_max = 10.0;
  const torch::Tensor img = in.image(ob);
  REQUIRE(img.sizes() == torch::IntArrayRef({2, 4, 5, 3}));
  for (int ch = 0; ch < 3; ++ch) CHECK(torch::allclose(img.select(3, ch), (ob.depth / 10.0).clamp(0, 1)));
  CHECK(img.max().item<float>() == 1.0f);  // 40 m clamps to depth_max
  ob.depth = torch::Tensor();
  CHECK_FALSE(in.image(ob).defined());  // no depth rendered -> no image (e = 0)
}

TEST_CASE("w/o velocity: the rollout, the policy step and the export never see the velocity", "[learn][ablation]") {
  for (const bool velocity : {true, false}) {
    INFO("velocity " << velocity);
    ImageEnv env(4);
    TrainConfig cfg = nav_config(velocity ? "" : "observation: {velocity: false}\n");
    ShacTrainer t(cfg, env);
    t.train_epoch();
    const torch::Tensor m = rollout_mean(t).slice(0, L::kVelocity, L::kVelocity + 3);
    if (velocity) CHECK(torch::allclose(m, torch::full({3}, kVelocity), 1e-3));
    else CHECK(m.abs().max().item<float>() == 0.0f);  // the actor input's velocity was 0 at every rollout step

    sim::Observation o = env.make();
    sim::Observation o2 = o;
    o2.obs = o.obs.clone();
    o2.obs.slice(1, L::kVelocity, L::kVelocity + 3).fill_(-7.0f);
    torch::Tensor h1 = t.agent().new_history(4), h2 = t.agent().new_history(4);
    const torch::Tensor a1 = t.agent().act_unfiltered(o, h1), a2 = t.agent().act_unfiltered(o2, h2);
    CHECK(torch::equal(a1, a2) == !velocity);

    const std::string path =
        (std::filesystem::temp_directory_path() / ("gradnav_switch_export_" + std::to_string(velocity) + ".pt")).string();
    t.agent().export_policy(path);
    torch::jit::Module mod = torch::jit::load(path);
    torch::Tensor hc = t.agent().new_history(4);  // a new episode: the filter passes the first action
    const auto r = mod.forward({o2.obs, o2.rgb, mod.run_method("initial_state", 4)}).toTuple();
    CHECK(torch::allclose(r->elements()[0].toTensor(), t.agent().act_unfiltered(o2, hc), 1e-4, 1e-5));
    CHECK((mod.attr("contract").toStringRef().find("velocity columns") != std::string::npos) == !velocity);
    std::filesystem::remove(path);
  }
  // The velocity columns must exist in the env's observation.
  const TrainConfig bad = nav_config("observation: {velocity: false}\n");
  struct Tiny : ImageEnv {
    using ImageEnv::ImageEnv;
    int64_t obs_dim() const override { return 4; }
  } tiny(2);
  CHECK_THROWS_WITH(ShacTrainer(bad, tiny), Catch::Contains("observation.velocity"));
}

TEST_CASE("w/o visual (backbone none) gives e = 0; w/ depth feeds the scaled depth, not the RGB, to the encoder",
          "[learn][ablation]") {
  const int64_t e0 = 2 * 16;  // e's first column in [o, z, e]
  {
    ImageEnv env(4);
    ShacTrainer t(nav_config("visual: {backbone: none}\n"), env);
    t.train_epoch();
    CHECK(rollout_mean(t).slice(0, e0).abs().max().item<float>() == 0.0f);
    sim::Observation o = env.make(), o2 = o;
    o2.rgb = torch::rand({4, kH, kW, 3});
    torch::Tensor h1 = t.agent().new_history(4), h2 = t.agent().new_history(4);
    CHECK(torch::equal(t.agent().act_unfiltered(o, h1), t.agent().act_unfiltered(o2, h2)));  // the image has no effect
  }
  for (const std::string input : {"rgb", "depth"}) {
    INFO("visual.input " << input);
    ImageEnv env(4);
    ShacTrainer t(nav_config("visual: {input: " + input + "}\n"), env);
    t.train_epoch();
    // The env's images are constant, so the rollout's mean e is the encoder's output on the image it was given.
    Agent p = t.agent();  // shares the weights
    const torch::Tensor e_rgb = p.visual->forward(torch::zeros({1, kH, kW, 3}))[0];
    const torch::Tensor e_depth = p.visual->forward(torch::full({1, kH, kW, 3}, kDepth / 10.0f))[0];
    const torch::Tensor e_seen = rollout_mean(t).slice(0, e0);
    CHECK(torch::allclose(e_seen, input == "depth" ? e_depth : e_rgb, 1e-3, 1e-4));
    CHECK_FALSE(torch::allclose(e_seen, input == "depth" ? e_rgb : e_depth, 1e-3, 1e-4));
    // The policy step agrees: with depth input only the depth matters.
    sim::Observation o = env.make(), o_rgb = o, o_depth = o;
    o_rgb.rgb = torch::rand({4, kH, kW, 3});
    o_depth.depth = torch::full({4, kH, kW}, 1.0f);
    torch::Tensor h = t.agent().new_history(4), hr = t.agent().new_history(4), hd = t.agent().new_history(4);
    const torch::Tensor a = t.agent().act_unfiltered(o, h);
    CHECK(torch::equal(a, t.agent().act_unfiltered(o_rgb, hr)) == (input == "depth"));
    CHECK(torch::equal(a, t.agent().act_unfiltered(o_depth, hd)) == (input == "rgb"));
  }
}

TEST_CASE("w/o CENet: z = 0 in the rollout and the policy step", "[learn][ablation]") {
  ImageEnv env(4);
  ShacTrainer t(nav_config("cenet: {enabled: false, encoder_units: [32], decoder_units: [16]}"), env);
  t.train_epoch();
  CHECK(rollout_mean(t).slice(0, 16, 32).abs().max().item<float>() == 0.0f);
  CHECK_FALSE(t.agent().use_cenet());
}

TEST_CASE("set_env: training continues on another env with the learning rate back at its start", "[learn][curriculum]") {
  TrainConfig cfg = nav_config("optim: {lr_schedule: cosine, lr_min: 0.0}\nactor: {units: [32, 32], lr: 1.0e-3}");
  REQUIRE(cfg.actor_lr == 1e-3);
  ImageEnv a(4), b(6);
  ShacTrainer t(cfg, a);
  t.train_epoch();
  const EpochStats s2 = t.train_epoch();
  CHECK(s2.lr == Approx(cfg.lr_at(1e-3, 1)));
  CHECK(s2.lr < 1e-3);
  const int a_steps = a.steps;
  t.set_env(b, 4);
  CHECK(t.epoch() == 2);  // the epoch count carries on
  const EpochStats s3 = t.train_epoch();
  CHECK(s3.lr == Approx(1e-3));  // reset to the initial value at the switch
  CHECK(b.resets == 1);          // rollouts restarted on the new env
  CHECK(b.steps == cfg.horizon);
  CHECK(a.steps == a_steps);     // the old env is no longer stepped
  const EpochStats s4 = t.train_epoch();
  CHECK(s4.lr == Approx(cfg.lr_at(1e-3, 1, 4)));
  CHECK(s4.lr == Approx(0.5e-3 * (1 + std::cos(M_PI / 4))));

  // The schedule survives a checkpoint.
  const std::string path = (std::filesystem::temp_directory_path() / "gradnav_set_env.pt").string();
  t.save(path);
  const EpochStats s5 = t.train_epoch();
  ImageEnv c(6);
  ShacTrainer u(cfg, c);
  u.load(path);
  CHECK(u.train_epoch().lr == Approx(s5.lr));
  std::filesystem::remove(path);

  // Observation sizes must match.
  HoverEnvConfig hc;
  hc.num_envs = 2;
  HoverEnv hover(hc);
  CHECK_THROWS_WITH(t.set_env(hover), Catch::Contains("set_env"));
}
