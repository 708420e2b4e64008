// The Trainer contract (learn/trainer.h), one suite run over every implementation - SHAC, BPTT and PPO - on the
// state-only hover task: epochs count, a seed fixes the updates, save + load continues exactly, checkpoints of
// another algorithm are refused, set_env keeps the networks, and the agent (learn/agent.h) acts the same whether
// it is called in C++ or exported as TorchScript and driven for a whole episode.
#include "tests/sim/torch_catch.h"

#include <filesystem>
#include <memory>

#include <torch/script.h>
#include <torch/torch.h>

#include "learn/bptt.h"
#include "learn/evaluate.h"
#include "learn/hover_env.h"
#include "learn/ppo.h"
#include "learn/shac.h"
#include "core/error.h"
#include "tests/learn/trainer_test_util.h"

using namespace gradnav;
using namespace gradnav::learn;

namespace {

using test::agent_state;
using test::kTinyHoverYaml;

struct Shac {
  static std::unique_ptr<Trainer> make(TrainEnv& env) {
    return std::make_unique<ShacTrainer>(TrainConfig::parse(kTinyHoverYaml, "contract.yaml"), env);
  }
};
struct Bptt {
  static std::unique_ptr<Trainer> make(TrainEnv& env) {
    return std::make_unique<BpttTrainer>(TrainConfig::parse(kTinyHoverYaml, "contract.yaml"), env);
  }
};
struct Ppo {
  static std::unique_ptr<Trainer> make(TrainEnv& env) {
    return std::make_unique<PpoTrainer>(
        PpoConfig::parse(std::string(kTinyHoverYaml) + "ppo: {epochs: 2, minibatches: 2}\n", "contract.yaml"), env);
  }
};

HoverEnvConfig env_config() { return TrainConfig::parse(kTinyHoverYaml, "contract.yaml").hover; }

bool same(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) { return test::bitwise_equal(a, b); }

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("gradnav_contract_" + name)).string();
}

}  // namespace

TEMPLATE_TEST_CASE("Trainer: train_epoch counts epochs and reports finite statistics", "[learn][contract]", Shac,
                   Bptt, Ppo) {
  HoverEnv env(env_config());
  const auto t = TestType::make(env);
  const std::vector<torch::Tensor> before = agent_state(*t);
  for (int e = 1; e <= 2; ++e) {
    const EpochStats st = t->train_epoch();
    CHECK(st.epoch == e);
    CHECK(std::isfinite(st.actor_loss));
    CHECK(std::isfinite(st.mean_step_reward));
    CHECK(st.seconds > 0);
    CHECK(st.stages.sum() <= st.seconds * 1.01 + 1e-3);
  }
  CHECK(t->epoch() == 2);
  CHECK(t->samples_per_epoch() == 16 * 8);
  CHECK_FALSE(same(before, agent_state(*t)));  // the policy learned something
}

TEMPLATE_TEST_CASE("Trainer: one seed, one sequence of updates", "[learn][contract]", Shac, Bptt, Ppo) {
  HoverEnv env_a(env_config()), env_b(env_config());
  const auto a = TestType::make(env_a), b = TestType::make(env_b);
  for (int e = 0; e < 2; ++e) {
    CHECK(a->train_epoch().actor_loss == b->train_epoch().actor_loss);
  }
  CHECK(same(agent_state(*a), agent_state(*b)));
}

TEMPLATE_TEST_CASE("Trainer: save + load continues exactly as the uninterrupted run", "[learn][contract]", Shac, Bptt,
                   Ppo) {
  HoverEnv env_a(env_config()), env_b(env_config()), env_c(env_config());
  const auto a = TestType::make(env_a);
  for (int e = 0; e < 3; ++e) a->train_epoch();

  const auto b = TestType::make(env_b);
  b->set_config_text("task: hover\n");
  b->train_epoch();
  const std::string path = temp_path(std::string(b->algorithm()) + ".pt");
  b->save(path);
  CHECK(Trainer::read_config_text(path) == "task: hover\n");

  const auto c = TestType::make(env_c);
  c->load(path);
  CHECK(c->epoch() == 1);
  CHECK(c->env_state_restored());
  c->train_epoch();
  const EpochStats last = c->train_epoch();
  CHECK(last.epoch == 3);
  CHECK(same(agent_state(*a), agent_state(*c)));
  std::filesystem::remove(path);
}

TEMPLATE_TEST_CASE("Trainer: a checkpoint of another algorithm is refused, naming the file", "[learn][contract]", Shac,
                   Bptt, Ppo) {
  HoverEnv env(env_config());
  const auto t = TestType::make(env);
  for (const auto& other : {Shac::make(env), Bptt::make(env), Ppo::make(env)}) {
    if (std::string(other->algorithm()) == t->algorithm()) continue;
    const std::string path = temp_path(std::string("other_") + other->algorithm() + ".pt");
    other->save(path);
    CHECK_THROWS_WITH(t->load(path), Catch::Contains(path) && Catch::Contains(other->algorithm()));
    // The agent's weights are the same kind in every algorithm: evaluation reads any of them.
    Agent agent = t->agent();
    CHECK_NOTHROW(agent.load_weights(path));
    std::filesystem::remove(path);
  }
  CHECK_THROWS_WITH(t->load(temp_path("none.pt")), Catch::Contains("not found"));
}

TEMPLATE_TEST_CASE("Trainer: set_env continues on another env and refuses other observation sizes", "[learn][contract]",
                   Shac, Bptt, Ppo) {
  HoverEnv env(env_config());
  HoverEnvConfig other_cfg = env_config();
  other_cfg.num_envs = 4;
  other_cfg.seed = 9;
  other_cfg.target = Eigen::Vector3d(-1.0, 0.5, 1.0);
  HoverEnv other(other_cfg);
  const auto t = TestType::make(env);
  t->train_epoch();
  t->set_env(other, 5);
  CHECK(&t->env() == &other);
  const EpochStats st = t->train_epoch();
  CHECK(st.epoch == 2);
  CHECK(st.lr == Approx(t->config().actor_lr));  // the schedule restarted
  CHECK(t->samples_per_epoch() == 16 * 4);

  struct Wider : HoverEnv {
    using HoverEnv::HoverEnv;
    int64_t privileged_dim() const override { return 15; }
  } wider(env_config());
  CHECK_THROWS_WITH(t->set_env(wider), Catch::Contains("set_env"));
}

TEMPLATE_TEST_CASE("Agent: the exported TorchScript policy, driven in a loop, flies the evaluation's episode",
                   "[learn][contract][export]", Shac, Bptt, Ppo) {
  HoverEnv train_env(env_config());
  const auto t = TestType::make(train_env);
  t->train_epoch();
  const Agent& agent = t->agent();
  const std::string path = temp_path(std::string("policy_") + t->algorithm() + ".pt");
  agent.export_policy(path);
  torch::jit::Module policy = torch::jit::load(path);

  // Two copies of one evaluation env: one flown by the C++ agent, one by the exported module.
  HoverEnvConfig ec = env_config();
  ec.seed = 1000;
  HoverEnv env_cpp(ec), env_ts(ec);
  torch::NoGradGuard ng;
  sim::Observation o_cpp = env_cpp.reset(), o_ts = env_ts.reset();
  Agent::State state = agent.initial_state(ec.num_envs);
  c10::IValue ts_state = policy.run_method("initial_state", ec.num_envs);
  const torch::Tensor no_image = torch::zeros({ec.num_envs, 1, 1, 3});  // backbone none: ignored
  double max_diff = 0.0;
  int filtered_steps = 0;
  std::vector<sim::EpisodeSummary> ends_cpp, ends_ts;
  for (int step = 0; step < ec.episode_length + 1; ++step) {
    const torch::Tensor prev = state.prev_action.clone();
    const torch::Tensor a_cpp = agent.act(o_cpp, state);
    const auto out = policy.forward({o_ts.obs.to(torch::kFloat), no_image, ts_state}).toTuple();
    const torch::Tensor a_ts = out->elements()[0].toTensor();
    ts_state = out->elements()[1];
    max_diff = std::max(max_diff, (a_cpp - a_ts).abs().max().item<double>());
    if (!prev.isnan().any().item<bool>()) ++filtered_steps;
    const sim::StepResult r_cpp = env_cpp.step(a_cpp), r_ts = env_ts.step(a_ts);
    ends_cpp.insert(ends_cpp.end(), r_cpp.finished.begin(), r_cpp.finished.end());
    ends_ts.insert(ends_ts.end(), r_ts.finished.begin(), r_ts.finished.end());
    Agent::reset_done(state, r_cpp.terminated.logical_or(r_cpp.truncated));
    ts_state = policy.run_method("reset", ts_state, r_ts.terminated.logical_or(r_ts.truncated));
    o_cpp = r_cpp.next;
    o_ts = r_ts.next;
  }
  INFO("max |a_cpp - a_ts| over the episode: " << max_diff);
  CHECK(max_diff < 1e-5);
  CHECK(filtered_steps > 0);  // the filter was in play
  REQUIRE(ends_cpp.size() == ends_ts.size());
  REQUIRE(ends_cpp.size() >= std::size_t(ec.num_envs));
  for (std::size_t i = 0; i < ends_cpp.size(); ++i) {
    CHECK(ends_cpp[i].env == ends_ts[i].env);
    CHECK(ends_cpp[i].length == ends_ts[i].length);
    CHECK(ends_cpp[i].episode_return == Approx(ends_ts[i].episode_return).epsilon(1e-4));
  }
  // learn::evaluate flies the same deterministic, filtered policy.
  HoverEnv env_eval(ec);
  EvalOptions eo;
  eo.frames = false;
  const EvalResult r = evaluate(agent, env_eval, ec.episode_length, eo);
  CHECK(r.n == ec.num_envs);
  for (int i = 0; i < r.n; ++i) {
    const sim::EpisodeSummary* first = nullptr;
    for (const sim::EpisodeSummary& s : ends_cpp)
      if (s.env == i && !first) first = &s;
    REQUIRE(first);
    CHECK(r.traces[std::size_t(i)].summary.episode_return == first->episode_return);
  }
  std::filesystem::remove(path);
}

TEST_CASE("wilson_interval: the 95 % score interval of a success rate", "[learn][evaluate]") {
  const auto [lo, hi] = wilson_interval(28, 30);
  CHECK(lo == Approx(0.787).margin(0.002));
  CHECK(hi == Approx(0.982).margin(0.002));
  const auto [lo0, hi0] = wilson_interval(0, 10);
  CHECK(lo0 == 0.0);
  CHECK(hi0 == Approx(0.278).margin(0.002));
  CHECK(wilson_interval(0, 0) == std::pair<double, double>(0.0, 1.0));
}
