#include "learn/agent.h"

#include <limits>
#include <thread>

#include "learn/checkpoint_io.h"
#include "core/error.h"

namespace gradnav::learn {

Agent::Agent(const TrainConfig& cfg, int64_t obs_dim, const std::function<void()>& before_cenet)
    : inputs_(cfg.policy_inputs()),
      use_rms_(cfg.obs_rms),
      use_cenet_(cfg.cenet_enabled),
      train_projection_(cfg.train_projection),
      lpf_(cfg.lpf),
      obs_dim_(obs_dim),
      embedding_(cfg.embedding),
      latent_(cfg.latent),
      history_(cfg.history) {
  check_policy_inputs(inputs_, obs_dim_);
  visual = VisualEncoder(cfg.task == "hover" ? std::string("none") : cfg.backbone, embedding_);
  if (!cfg.backbone_weights.empty()) visual->load_backbone(cfg.backbone_weights);
  visual->threads = cfg.env.num_threads > 0 ? cfg.env.num_threads : int(std::max(1u, std::thread::hardware_concurrency()));
  actor = Actor(input_dim(), cfg.actor_units, 4, cfg.log_std_init);
  if (before_cenet) before_cenet();
  cenet = CENet(history_, step_dim(), obs_dim_, latent_, cfg.cenet_encoder_units, cfg.cenet_decoder_units);
  obs_rms = RunningMeanStd(input_dim());
  train_projection_ = train_projection_ && visual->features;
  if (train_projection_)
    for (auto& p : visual->fc->parameters()) p.set_requires_grad(true);
}

std::vector<torch::Tensor> Agent::actor_parameters() const {
  std::vector<torch::Tensor> out = actor->parameters();
  if (train_projection_)
    for (const auto& p : visual->fc->parameters()) out.push_back(p);
  return out;
}

std::vector<std::pair<std::string, torch::nn::Module*>> Agent::modules() const {
  return {{"actor", actor.ptr().get()}, {"cenet", cenet.ptr().get()}, {"visual", visual.ptr().get()},
          {"rms_actor", obs_rms.ptr().get()}};
}

torch::Tensor Agent::new_history(int64_t n) const { return torch::zeros({n, history_, step_dim()}); }

torch::Tensor Agent::push(const torch::Tensor& history, const torch::Tensor& step) {
  return torch::cat({history.slice(1, 1), step.unsqueeze(1)}, 1);
}

torch::Tensor Agent::embed(const sim::Observation& o) const {
  VisualEncoder v = visual;  // a handle: forward is not const
  if (!o.rgb.defined() || !v->features) return torch::zeros({o.obs.size(0), embedding_});
  if (train_projection_) {
    torch::Tensor f;
    {
      torch::NoGradGuard ng;  // the actor's gradient stops at fc (a backbone trained by the aux loss too)
      f = v->pooled(o.rgb);
    }
    return v->project(f);  // graph to fc
  }
  return v->forward(o.rgb);
}

torch::Tensor Agent::step_features(const sim::Observation& o, torch::Tensor* e_out) const {
  const torch::Tensor e = embed(o);
  if (e_out) *e_out = e;
  return torch::cat({o.obs.detach().to(torch::kFloat), e.detach()}, 1);
}

torch::Tensor Agent::sample_latent(const torch::Tensor& history, const torch::Tensor& eps) const {
  torch::NoGradGuard ng;
  if (!use_cenet_) return torch::zeros({history.size(0), latent_});
  CENet c = cenet;
  return c->forward_with_noise(history, eps).z;
}

torch::Tensor Agent::filter(const torch::Tensor& a, const torch::Tensor& fresh, const torch::Tensor& prev) const {
  if (lpf_ >= 1.0) return a;
  return torch::where(fresh.unsqueeze(1), a, lpf_ * a + (1.0 - lpf_) * prev);
}

Agent::State Agent::initial_state(int64_t n) const {
  return {new_history(n), torch::full({n, 4}, std::numeric_limits<float>::quiet_NaN())};
}

torch::Tensor Agent::act_unfiltered(const sim::Observation& obs, torch::Tensor& history) const {
  Actor a = actor;
  CENet c = cenet;
  VisualEncoder v = visual;
  RunningMeanStd r = obs_rms;
  return policy_act(a, c, v, use_rms_ ? &r : nullptr, use_cenet_, obs.obs, inputs_.image(obs), history, inputs_);
}

torch::Tensor Agent::act(const sim::Observation& obs, State& state) const {
  torch::NoGradGuard ng;
  const torch::Tensor a = act_unfiltered(obs, state.history);
  const torch::Tensor a_f = filter(a, state.prev_action.isnan().any(1), state.prev_action);  // NaN: episode start
  state.prev_action = a_f;
  return a_f;
}

void Agent::reset_done(State& state, const torch::Tensor& done) {
  const int64_t n = done.size(0);
  state.history = torch::where(done.view({n, 1, 1}), torch::zeros_like(state.history), state.history);
  state.prev_action = torch::where(done.view({n, 1}), torch::full_like(state.prev_action, NAN), state.prev_action);
}

void Agent::export_policy(const std::string& path) const {
  Actor a = actor;
  CENet c = cenet;
  VisualEncoder v = visual;
  RunningMeanStd r = obs_rms;
  learn::export_policy(path, a, c, v, use_rms_ ? &r : nullptr, use_cenet_, obs_dim_, inputs_, lpf_);
}

void Agent::load_weights(const std::string& path) {
  checkpoint::Reader ar(path);
  ar.check_dims(obs_dim_, embedding_, latent_, history_);
  for (const auto& [key, m] : modules()) ar.module(key, *m);
}

}  // namespace gradnav::learn
