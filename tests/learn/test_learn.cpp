// learn/: networks, CENet, visual backbones, normalizer, SHAC on the state-only hover task, checkpoints, resume.
#include <algorithm>

#include <filesystem>
#include <fstream>

#include <torch/script.h>
#include <torch/torch.h>

#include "core/error.h"
#include "learn/hover_env.h"
#include "learn/networks.h"
#include "learn/shac.h"
#include "learn/train_config.h"
#include "tests/sim/torch_catch.h"
#include "tests/learn/curve_stats.h"
#include "tests/learn/trainer_test_util.h"
#include "tests/temp_dir.h"

using namespace gradnav;
using namespace gradnav::learn;

namespace {

using gradnav::learn::test::mean_over;

using U = std::vector<int64_t>;

using gradnav::test::TempDir;

// A small, fast hover configuration (networks narrower than the paper's so the test stays short).
TrainConfig hover_config() {
  TrainConfig c = TrainConfig::parse(R"(
task: hover
seed: 3
num_threads: 1
max_epochs: 60
horizon: 32
actor: {units: [64, 64], lr: 2e-3}
critic: {units: [64, 64], lr: 2e-3, iterations: 4, num_batch: 4}
cenet: {encoder_units: [64], decoder_units: [32], latent: 4, lr: 1e-3}
optim: {lr_schedule: constant}
hover: {num_envs: 32, episode_length: 60, seed: 5}
)", "hover_test.yaml");
  return c;
}

using learn::test::bitwise_equal;

std::vector<torch::Tensor> all_params(const Trainer& t) { return learn::test::agent_state(t); }

// Builds a TorchScript module with the same parameter tree as `m` (what a scripted torchvision model provides).
torch::jit::Module to_jit(const torch::nn::Module& m, const std::string& qual) {
  torch::jit::Module j(c10::QualifiedName("__torch__." + qual));
  for (const auto& p : m.named_parameters(false)) j.register_parameter(p.key(), p.value().detach().clone(), false);
  for (const auto& c : m.named_children()) j.register_module(c.key(), to_jit(*c.value(), qual + "_" + c.key()));
  return j;
}

}  // namespace

TEST_CASE("actor: 512-256-128 ELU+LayerNorm MLP, tanh-squashed, learnable state-independent log-std", "[learn]") {
  torch::manual_seed(0);
  Actor actor(56, U{512, 256, 128}, 4, -1.0);
  const torch::Tensor x = torch::randn({8, 56});
  const torch::Tensor a = actor->act(x, true);
  CHECK(a.sizes() == torch::IntArrayRef({8, 4}));
  CHECK(a.abs().max().item<float>() < 1.0f);
  CHECK(torch::allclose(actor->act(x, false), torch::tanh(actor->mean(x))));
  CHECK(actor->log_std.sizes() == torch::IntArrayRef({4}));
  CHECK(actor->log_std[0].item<float>() == Approx(-1.0));
  // The reparameterized sample carries gradient to the log-std.
  a.sum().backward();
  REQUIRE(actor->log_std.grad().defined());
  CHECK(actor->log_std.grad().abs().sum().item<float>() > 0.0f);
  // Layers: Linear, ELU, LayerNorm per hidden width.
  int layer_norms = 0;
  for (auto& m : actor->modules(false))
    if (m->as<torch::nn::LayerNorm>()) ++layer_norms;
  CHECK(layer_norms == 3);
}

TEST_CASE("critic: V(s, z) is one value per row", "[learn]") {
  Critic critic(59, U{512, 256, 128});
  CHECK(critic->forward(torch::randn({5, 59})).sizes() == torch::IntArrayRef({5}));
}

TEST_CASE("CENet: history -> z in R^16 and a reconstruction of o_{t+1}; loss = MSE + beta KL", "[learn]") {
  torch::manual_seed(1);
  CENet net(5, 40, 16, 16, U{256, 256, 256}, U{32, 64, 128, 256});
  const torch::Tensor h = torch::randn({6, 5, 40});
  const CENetImpl::Out o = net->forward(h, true);
  CHECK(o.z.sizes() == torch::IntArrayRef({6, 16}));
  CHECK(o.recon.sizes() == torch::IntArrayRef({6, 16}));
  const CENetImpl::Out det = net->forward(h, false);
  CHECK(torch::equal(det.z, det.mu));
  const torch::Tensor target = torch::randn({6, 16});
  double recon = 0, kl = 0;
  const double l0 = CENetImpl::loss(det, target, 0.0, &recon, &kl).item<double>();
  const double l1 = CENetImpl::loss(det, target, 1.0).item<double>();
  CHECK(l0 == Approx(recon).epsilon(1e-5));
  CHECK(l1 == Approx(recon + kl).epsilon(1e-4));
  CHECK(kl >= 0.0);
}

TEST_CASE("CENet: the loss decreases on recorded histories", "[learn]") {
  // Histories and next observations recorded from the hover task under a random policy.
  TrainConfig cfg = hover_config();
  HoverEnv env(cfg.hover);
  torch::manual_seed(2);
  std::vector<torch::Tensor> hs, ts;
  torch::Tensor hist = torch::zeros({cfg.hover.num_envs, 5, 14});
  sim::Observation o = env.reset();
  {
    torch::NoGradGuard ng;
    for (int t = 0; t < 40; ++t) {
      hist = torch::cat({hist.slice(1, 1), o.obs.unsqueeze(1)}, 1);
      sim::StepResult r = env.step(0.3 * torch::randn({cfg.hover.num_envs, 4}).clamp(-1, 1));
      if (t >= 5) {
        hs.push_back(hist.clone());
        ts.push_back(r.final.obs.clone());
      }
      o = r.next;
    }
  }
  const torch::Tensor H = torch::cat(hs), O = torch::cat(ts);
  CENet net(5, 14, 14, 16, U{256, 256, 256}, U{32, 64, 128, 256});
  torch::optim::AdamW opt(net->parameters(), torch::optim::AdamWOptions(5e-4).betas({0.7, 0.95}));
  auto at = [&]() {
    torch::NoGradGuard ng;
    return CENetImpl::loss(net->forward(H, false), O, 1.0).item<double>();
  };
  const double before = at();
  for (int it = 0; it < 150; ++it) {
    const torch::Tensor l = CENetImpl::loss(net->forward(H, true), O, 1.0);
    opt.zero_grad();
    l.backward();
    opt.step();
  }
  const double after = at();
  INFO("CENet loss " << before << " -> " << after);
  CHECK(after < 0.5 * before);
}

TEST_CASE("visual encoder: frozen backbone -> 512 -> e in R^24, no gradient", "[learn]") {
  torch::manual_seed(3);
  VisualEncoder enc("small_cnn", 24);
  const torch::Tensor rgb = torch::rand({3, 36, 64, 3});
  const torch::Tensor e = enc->forward(rgb);
  CHECK(e.sizes() == torch::IntArrayRef({3, 24}));
  CHECK_FALSE(e.requires_grad());
  for (auto& p : enc->parameters()) CHECK_FALSE(p.requires_grad());
  // Different images give different embeddings (the features are not constant).
  CHECK((e[0] - e[1]).abs().sum().item<float>() > 0.0f);
  CHECK_THROWS_AS(VisualEncoder("resnet", 24), Error);
}

TEST_CASE("visual encoder: a batch's features are the same for any thread count", "[learn]") {
  // The backbone takes the batch in chunks of kChunk images that may run side by side; the features must not
  // depend on the thread count, and a chunk's on the other images.
  torch::manual_seed(4);
  VisualEncoder enc("small_cnn", 24);
  const int64_t n = 2 * VisualEncoderImpl::kChunk + 5;
  const torch::Tensor rgb = torch::rand({n, 36, 64, 3});
  torch::NoGradGuard ng;
  enc->threads = 1;
  const torch::Tensor one = enc->pooled(rgb);
  enc->threads = 3;
  const torch::Tensor three = enc->pooled(rgb);
  CHECK(torch::equal(one, three));
  CHECK(torch::equal(enc->forward(rgb), enc->fc->forward(one)));
  // Each chunk's features are those of the chunk encoded on its own (a lone image may take other kernels, so
  // the chunk size is fixed, not the thread count's).
  const int64_t k = VisualEncoderImpl::kChunk;
  CHECK(torch::equal(three.narrow(0, k, k), enc->pooled(rgb.narrow(0, k, k))));
  CHECK(torch::equal(three.narrow(0, 2 * k, 5), enc->pooled(rgb.narrow(0, 2 * k, 5))));
}

TEST_CASE("visual encoder: with autograd the graph reaches the backbone", "[learn]") {
  torch::manual_seed(5);
  VisualEncoder enc("small_cnn", 24);
  enc->threads = 2;
  const torch::Tensor rgb = torch::rand({VisualEncoderImpl::kChunk + 3, 36, 64, 3});
  for (auto& p : enc->features->parameters()) p.set_requires_grad(true);
  const torch::Tensor f = enc->pooled(rgb);
  CHECK(f.requires_grad());
  f.sum().backward();
  for (auto& p : enc->features->parameters()) CHECK(p.grad().defined());
}

TEST_CASE("visual encoder: SqueezeNet 1.1 weights load from a TorchScript file with torchvision's names", "[learn]") {
  const TempDir tmp("test_learn_squeezenet");
  torch::manual_seed(4);
  torch::nn::Sequential src = squeezenet11_features();
  torch::jit::Module root(c10::QualifiedName("__torch__.SqueezeNet"));
  root.register_module("features", to_jit(*src, "Features"));
  const std::string path = tmp.path("squeezenet1_1.pt");
  root.save(path);

  VisualEncoder enc("squeezenet", 24);
  // torchvision names: features.0.weight (first conv), features.3.squeeze.weight (first Fire), ...
  auto params = enc->named_parameters(true);
  REQUIRE(params.contains("features.0.weight"));
  REQUIRE(params.contains("features.3.squeeze.weight"));
  REQUIRE(params.contains("features.12.expand3x3.bias"));
  CHECK(params["features.0.weight"].sizes() == torch::IntArrayRef({64, 3, 3, 3}));
  CHECK_FALSE(torch::equal(params["features.0.weight"], src->named_parameters()["0.weight"]));
  enc->load_backbone(path);
  for (const auto& p : src->named_parameters(true)) CHECK(torch::equal(params["features." + p.key()], p.value()));
  CHECK(enc->forward(torch::rand({2, 36, 64, 3})).sizes() == torch::IntArrayRef({2, 24}));

  // A file with the wrong architecture is refused with the parameter's name.
  torch::jit::Module bad(c10::QualifiedName("__torch__.Bad"));
  bad.register_module("features", to_jit(*small_cnn_features(), "BadFeatures"));
  bad.save(tmp.path("bad.pt"));
  CHECK_THROWS_WITH(enc->load_backbone(tmp.path("bad.pt")), Catch::Contains("features."));
  CHECK_THROWS_WITH(enc->load_backbone(tmp.path("missing.pt")), Catch::Contains("not found"));
  std::ofstream(tmp.path("garbage.pt")) << "not a zip";
  CHECK_THROWS_WITH(enc->load_backbone(tmp.path("garbage.pt")), Catch::Contains("not a TorchScript file"));
}

TEST_CASE("running mean/std: parallel merge equals the statistics of all data", "[learn]") {
  torch::manual_seed(5);
  RunningMeanStd rms(3);
  const torch::Tensor a = torch::randn({100, 3}) * 2 + 1, b = torch::randn({50, 3}) * 0.5 - 3;
  rms->update(a);
  rms->update(b);
  const torch::Tensor all = torch::cat({a, b}).to(torch::kFloat64);
  CHECK(torch::allclose(rms->mean, all.mean(0), 1e-4, 1e-5));
  CHECK(torch::allclose(rms->var, all.var(0, false), 1e-4, 1e-4));
  const torch::Tensor n = rms->normalize(all.to(torch::kFloat));
  CHECK(n.mean(0).abs().max().item<float>() < 1e-3);
  CHECK(n.std(0).sub(1).abs().max().item<float>() < 1e-2);
}

TEST_CASE("config: the paper config carries the paper's table; unknown keys are rejected", "[learn]") {
  const TrainConfig p = TrainConfig::load(std::string(GRADNAV_TEST_DATA_DIR) + "/../../experiments/configs/paper.yaml");
  CHECK(p.horizon == 32);
  CHECK(p.env.num_envs == 128);
  CHECK(p.max_epochs == 600);
  CHECK(p.gamma == 0.99);
  CHECK(p.lambda == 0.95);
  CHECK(p.critic_iterations == 16);
  CHECK((p.actor_units == U{512, 256, 128}));
  CHECK(p.beta1 == 0.7);
  CHECK(p.beta2 == 0.95);
  CHECK(p.backbone == "squeezenet");
  const TrainConfig d = TrainConfig::load(std::string(GRADNAV_TEST_DATA_DIR) + "/../../experiments/configs/default.yaml");
  CHECK(d.backbone == "small_cnn");
  CHECK(d.validation_interval == 25);  // the default picks best_val.pt on seed 77 ...
  CHECK((d.eval_seeds == std::vector<std::uint64_t>{1000, 2000, 3000}));  // k/30 on three evaluation seeds
  CHECK(std::find(d.eval_seeds.begin(), d.eval_seeds.end(), d.validation_seed) == d.eval_seeds.end());  // never
  CHECK(std::find(d.eval_seeds.begin(), d.eval_seeds.end(), d.env.seed) == d.eval_seeds.end());  // on their starts
  CHECK(p.validation_interval == 0);  // the paper picks its "best policy" by training reward
  CHECK_THROWS_WITH(TrainConfig::parse("validation: {interval: 5, seed: 1000}", "x.yaml"),
                    Catch::Contains("validation.seed"));
  CHECK_THROWS_WITH(TrainConfig::parse("validation: {interval: 5, seed: 3000}", "x.yaml"),
                    Catch::Contains("evaluation seed"));
  CHECK_THROWS_WITH(TrainConfig::parse("env: {seed: 2000}", "x.yaml"), Catch::Contains("evaluation seed"));
  CHECK_THROWS_WITH(TrainConfig::parse("eval: {seeds: [4, 5, 4]}", "x.yaml"), Catch::Contains("listed twice"));
  CHECK_THROWS_WITH(TrainConfig::parse("eval: {seeds: []}", "x.yaml"), Catch::Contains("eval.seeds"));
  CHECK_THROWS_WITH(TrainConfig::parse("eval: {seed: 4, seeds: [5]}", "x.yaml"), Catch::Contains("not both"));
  CHECK((TrainConfig::parse("eval: {seed: 4}", "x.yaml").eval_seeds == std::vector<std::uint64_t>{4}));
  CHECK_THROWS_WITH(TrainConfig::parse("validation: {every: 5}", "x.yaml"), Catch::Contains("every"));
  CHECK_THROWS_WITH(TrainConfig::parse("actor: {lr: 1e-4, lrr: 2}", "x.yaml"), Catch::Contains("lrr"));
  CHECK_THROWS_WITH(TrainConfig::parse("horizon: 0", "x.yaml"), Catch::Contains("horizon"));
  CHECK_THROWS_WITH(TrainConfig::parse("optim: {lr_schedule: step}", "x.yaml"), Catch::Contains("lr_schedule"));
  // Cosine schedule: lr0 at epoch 0, lr_min at the end.
  CHECK(p.lr_at(1e-4, 0) == Approx(1e-4));
  CHECK(p.lr_at(1e-4, p.max_epochs) == Approx(1e-5));
}

TEST_CASE("SHAC improves the return on the state-only hover task", "[learn][slow]") {
  TrainConfig cfg = hover_config();
  HoverEnv env(cfg.hover);
  ShacTrainer trainer(cfg, env);
  std::vector<double> step_reward;
  for (int e = 0; e < cfg.max_epochs; ++e) step_reward.push_back(trainer.train_epoch().mean_step_reward);
  const double first = mean_over(step_reward, 0, 5), last = mean_over(step_reward, cfg.max_epochs - 5, cfg.max_epochs);
  INFO("mean reward per step: first 5 epochs " << first << ", last 5 " << last);
  CHECK(last > first + 0.3);
}

TEST_CASE("NaN/Inf guard: a non-finite loss skips the actor update and is counted", "[learn]") {
  // Wraps the hover task and poisons the rewards of one step.
  struct Poisoned : TrainEnv {
    HoverEnv inner;
    int calls = 0;
    explicit Poisoned(const HoverEnvConfig& c) : inner(c) {}
    int num_envs() const override { return inner.num_envs(); }
    int64_t obs_dim() const override { return inner.obs_dim(); }
    int64_t privileged_dim() const override { return inner.privileged_dim(); }
    sim::Observation reset() override { return inner.reset(); }
    sim::StepResult step(const at::Tensor& a) override {
      sim::StepResult r = inner.step(a);
      if (++calls == 3) r.reward = r.reward * std::numeric_limits<float>::quiet_NaN();
      return r;
    }
    void detach() override { inner.detach(); }
    const sim::Observation& observation() const override { return inner.observation(); }
  };
  TrainConfig cfg = hover_config();
  Poisoned env(cfg.hover);
  ShacTrainer trainer(cfg, env);
  const std::vector<torch::Tensor> before = [&] {
    std::vector<torch::Tensor> v;
    for (auto& p : trainer.agent().actor->parameters()) v.push_back(p.detach().clone());
    return v;
  }();
  const EpochStats s1 = trainer.train_epoch();
  CHECK(s1.skipped);
  CHECK(s1.skipped_total == 1);
  auto after = trainer.agent().actor->parameters();
  for (std::size_t i = 0; i < before.size(); ++i) CHECK(torch::equal(before[i], after[i].detach()));
  const EpochStats s2 = trainer.train_epoch();
  CHECK_FALSE(s2.skipped);
  CHECK(s2.skipped_total == 1);
}

TEST_CASE("checkpoint round trip and identical resume", "[learn]") {
  const TempDir tmp("test_learn_resume");
  TrainConfig cfg = hover_config();

  // Uninterrupted: 4 epochs.
  HoverEnv env_a(cfg.hover);
  ShacTrainer a(cfg, env_a);
  std::vector<EpochStats> sa;
  for (int e = 0; e < 4; ++e) sa.push_back(a.train_epoch());

  // Interrupted after 2 epochs, saved, restored into a fresh trainer and env, 2 more epochs.
  HoverEnv env_b(cfg.hover);
  ShacTrainer b(cfg, env_b);
  b.set_config_text("task: hover\n");
  b.train_epoch();
  b.train_epoch();
  const std::string path = tmp.path("ckpt.pt");
  b.save(path);
  for (const auto& entry : std::filesystem::directory_iterator(tmp.dir))  // no temporary file left behind
    CHECK(entry.path().filename().string().rfind(".tmp", 0) == std::string::npos);
  CHECK(ShacTrainer::read_config_text(path) == "task: hover\n");

  HoverEnv env_c(cfg.hover);
  ShacTrainer c(cfg, env_c);
  c.load(path);
  CHECK(c.epoch() == 2);
  CHECK(bitwise_equal(all_params(b), all_params(c)));  // round trip
  const EpochStats s3 = c.train_epoch();
  const EpochStats s4 = c.train_epoch();
  CHECK(s3.actor_loss == sa[2].actor_loss);
  CHECK(s4.actor_loss == sa[3].actor_loss);
  CHECK(s4.critic_loss == sa[3].critic_loss);
  CHECK(bitwise_equal(all_params(a), all_params(c)));

  // Mismatched configuration and bad files are refused with the path.
  TrainConfig other = cfg;
  other.latent = 8;
  HoverEnv env_d(cfg.hover);
  ShacTrainer d(other, env_d);
  CHECK_THROWS_WITH(d.load(path), Catch::Contains("ckpt.pt"));
  CHECK_THROWS_WITH(d.load(tmp.path("none.pt")), Catch::Contains("not found"));
}

TEST_CASE("export: one TorchScript module (encoder + CENet + actor + normalizer) reproduces the C++ actions", "[learn]") {
  const TempDir tmp("test_learn_export");
  for (const std::string backbone : {"small_cnn", "small_cnn_global", "squeezenet"}) {
    torch::manual_seed(7);
    Actor actor(16 + 16 + 24, U{64, 32}, 4, -1.0);
    CENet cenet(5, 16 + 24, 16, 16, U{32, 32}, U{16, 32});
    VisualEncoder visual(backbone, 24);
    RunningMeanStd rms(16 + 16 + 24);
    rms->update(torch::randn({50, 56}) * 3 + 1);
    const std::string path = tmp.path("policy_" + backbone + ".pt");
    export_policy(path, actor, cenet, visual, rms.get() ? &rms : nullptr, true, 16);
    torch::jit::Module m = torch::jit::load(path);
    CHECK(m.attr("contract").toStringRef().find("obs [N,16]") != std::string::npos);
    torch::Tensor h_cpp = torch::zeros({3, 5, 40});
    c10::IValue state = m.run_method("initial_state", 3);  // no filter (lpf 1): the state is the history
    REQUIRE(state.toTuple()->elements()[0].toTensor().sizes() == h_cpp.sizes());
    for (int step = 0; step < 3; ++step) {
      const torch::Tensor obs = torch::randn({3, 16}), rgb = torch::rand({3, 36, 64, 3});
      const torch::Tensor a_cpp = policy_act(actor, cenet, visual, &rms, true, obs, rgb, h_cpp);
      const auto out = m.forward({obs, rgb, state}).toTuple();
      const torch::Tensor a_ts = out->elements()[0].toTensor();
      state = out->elements()[1];
      const torch::Tensor h_ts = state.toTuple()->elements()[0].toTensor();
      INFO(backbone << " step " << step << ": max |a_cpp - a_ts| = " << (a_cpp - a_ts).abs().max().item<float>());
      CHECK(torch::allclose(a_cpp, a_ts, 1e-4, 1e-5));
      CHECK(torch::allclose(h_cpp, h_ts, 1e-4, 1e-5));
    }
  }
}
