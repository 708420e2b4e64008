#include "learn/bptt.h"

#include <chrono>
#include <cmath>
#include <limits>

#include <ATen/CPUGeneratorImpl.h>

namespace gradnav::learn {

namespace {

constexpr std::size_t kStatWindow = 100;

torch::Tensor push(const torch::Tensor& hist, const torch::Tensor& f) {
  return torch::cat({hist.slice(1, 1), f.unsqueeze(1)}, 1);
}
double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
void set_lr(torch::optim::Optimizer& opt, double lr) {
  for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr);
}
double mean_of(const std::deque<double>& d) {
  if (d.empty()) return std::numeric_limits<double>::quiet_NaN();
  double s = 0;
  for (double x : d) s += x;
  return s / double(d.size());
}

}  // namespace

BpttTrainer::BpttTrainer(const TrainConfig& config, TrainEnv& env)
    : cfg_(config), env_(env), in_(config.policy_inputs()) {
  torch::set_num_threads(cfg_.num_threads);
  torch::manual_seed(cfg_.seed);
  obs_dim_ = env.obs_dim();
  check_policy_inputs(in_, obs_dim_);
  const int64_t emb = cfg_.embedding, lat = cfg_.latent;
  step_dim_ = obs_dim_ + emb;
  actor_in_ = obs_dim_ + lat + emb;
  visual_ = VisualEncoder(cfg_.task == "hover" ? std::string("none") : cfg_.backbone, emb);
  if (!cfg_.backbone_weights.empty()) visual_->load_backbone(cfg_.backbone_weights);
  actor_ = Actor(actor_in_, cfg_.actor_units, 4, cfg_.log_std_init);
  cenet_ = CENet(cfg_.history, step_dim_, obs_dim_, lat, cfg_.cenet_encoder_units, cfg_.cenet_decoder_units);
  rms_actor_ = RunningMeanStd(actor_in_);
  auto opts = [&](double lr, double wd) {
    return torch::optim::AdamWOptions(lr).betas({cfg_.beta1, cfg_.beta2}).weight_decay(wd);
  };
  actor_opt_ = std::make_unique<torch::optim::AdamW>(actor_->parameters(), opts(cfg_.actor_lr, cfg_.weight_decay));
  cenet_opt_ =
      std::make_unique<torch::optim::AdamW>(cenet_->parameters(), opts(cfg_.cenet_lr, cfg_.cenet_weight_decay));
  gen_ = at::make_generator<at::CPUGeneratorImpl>(cfg_.seed);
}

BpttTrainer::~BpttTrainer() = default;

Policy BpttTrainer::policy() const {
  Policy p;
  p.actor = actor_;
  p.cenet = cenet_;
  p.visual = visual_;
  p.obs_rms = rms_actor_;
  p.use_rms = cfg_.obs_rms;
  p.use_cenet = cfg_.cenet_enabled;
  p.inputs = in_;
  p.history = cfg_.history;
  p.latent = cfg_.latent;
  return p;
}

torch::Tensor BpttTrainer::new_history(int64_t n) const { return torch::zeros({n, cfg_.history, step_dim_}); }

torch::Tensor BpttTrainer::step_features(const sim::Observation& o, torch::Tensor* e_out) {
  const int64_t n = o.obs.size(0);
  torch::Tensor e = o.rgb.defined() && visual_->features ? visual_->forward(o.rgb) : torch::zeros({n, cfg_.embedding});
  if (e_out) *e_out = e;
  return torch::cat({o.obs.detach().to(torch::kFloat), e}, 1);
}

torch::Tensor BpttTrainer::act_eval(const sim::Observation& obs, torch::Tensor& history) {
  return policy_act(actor_, cenet_, visual_, cfg_.obs_rms ? &rms_actor_ : nullptr, cfg_.cenet_enabled, obs.obs,
                    in_.image(obs), history, in_);
}

EpochStats BpttTrainer::train_epoch() {
  const double t0 = now_s();
  const EnvStageClock env_clock(env_);
  const int T = cfg_.horizon;
  const int64_t N = env_.num_envs();
  const double gamma = cfg_.gamma;
  torch::set_num_threads(cfg_.num_threads);
  if (!started_) {
    cur_ = in_.view(env_.reset());
    hist_ = push(new_history(N), step_features(cur_, &e_cur_));
    lpf_prev_ = torch::zeros({N, 4});
    fresh_ = torch::ones({N}, torch::kBool);
    started_ = true;
  }
  env_.detach();
  {
    const sim::Observation& o = env_.observation();
    cur_.obs = in_.obs(o.obs);
    cur_.privileged = o.privileged;
  }
  set_lr(*actor_opt_, cfg_.lr_at(cfg_.actor_lr, epoch_));
  set_lr(*cenet_opt_, cfg_.lr_at(cfg_.cenet_lr, epoch_));
  const torch::Tensor ma = rms_actor_->mean.clone(), va = rms_actor_->var.clone();
  auto norm_a = [&](const torch::Tensor& x) { return cfg_.obs_rms ? RunningMeanStdImpl::normalize_with(x, ma, va) : x; };
  auto latent = [&](const torch::Tensor& hist) {
    torch::NoGradGuard ng;
    if (!cfg_.cenet_enabled) return torch::zeros({hist.size(0), int64_t(cfg_.latent)});
    return cenet_->forward(hist, true, gen_).z;
  };

  torch::Tensor loss = torch::zeros({});
  torch::Tensor R = torch::zeros({N}), gk = torch::ones({N});
  std::vector<torch::Tensor> vae_h, vae_t;
  double reward_sum = 0.0;
  FaultCounter faults;
  for (int i = 0; i < T; ++i) {
    const torch::Tensor z = latent(hist_);
    const torch::Tensor xa = torch::cat({cur_.obs.to(torch::kFloat), z, e_cur_}, 1);
    const torch::Tensor a = actor_->act(norm_a(xa), true, gen_);
    const torch::Tensor a_f = cfg_.lpf >= 1.0 ? a
                              : torch::where(fresh_.unsqueeze(1), a, cfg_.lpf * a + (1.0 - cfg_.lpf) * lpf_prev_);
    sim::StepResult res = env_.step(a_f);
    res.next = in_.view(res.next);
    res.final = in_.view(res.final);
    const torch::Tensor r = res.reward.to(torch::kFloat);
    faults.add(res, r);
    const torch::Tensor done = res.terminated.logical_or(res.truncated);
    const bool any_done = !res.finished.empty() || done.any().item<bool>();
    rms_actor_->update(xa);

    torch::Tensor e_next;
    const torch::Tensor f_next = step_features(res.next, &e_next);
    // The whole-episode loss: discounted sub-episode sums, cut at done, no value bootstrap.
    R = R + gk * r;
    if (i < T - 1) loss = loss - (R * done.to(torch::kFloat)).sum();
    else loss = loss - R.sum();
    R = torch::where(done, torch::zeros_like(R), R);
    gk = torch::where(done, torch::ones_like(gk), gk * gamma);
    reward_sum += r.detach().sum().item<double>();

    const torch::Tensor keep = done.logical_not().nonzero().squeeze(1);
    vae_h.push_back(hist_.index_select(0, keep));
    vae_t.push_back(res.final.obs.detach().to(torch::kFloat).index_select(0, keep));
    // The history continues with the next step's features (the pre-reset image's features only matter for the
    // critic's bootstrap in SHAC, which BPTT does not have).
    torch::Tensor hist_next = push(hist_, f_next);
    if (any_done) hist_next = torch::where(done.view({N, 1, 1}), push(new_history(N), f_next), hist_next);
    for (const sim::EpisodeSummary& s : res.finished) {
      ep_returns_.push_back(s.episode_return);
      ep_lengths_.push_back(double(s.length));
      ep_success_.push_back(s.success ? 1.0 : 0.0);
      if (ep_returns_.size() > kStatWindow) {
        ep_returns_.pop_front();
        ep_lengths_.pop_front();
        ep_success_.pop_front();
      }
      ++episodes_;
    }
    hist_ = hist_next;
    e_cur_ = e_next;
    cur_ = res.next;
    fresh_ = done;
    lpf_prev_ = a_f.detach();
  }

  EpochStats st;
  loss = loss / double(T * N);
  st.actor_loss = loss.item<double>();
  actor_opt_->zero_grad();
  const std::vector<torch::Tensor> params = actor_->parameters();
  bool ok = std::isfinite(st.actor_loss);
  if (ok) {
    loss.backward();
    double s = 0.0;
    for (const auto& p : params)
      if (p.grad().defined()) s += p.grad().pow(2).sum().item<double>();
    st.grad_norm = std::sqrt(s);
    ok = std::isfinite(st.grad_norm) && st.grad_norm <= 1e6;
  }
  if (ok) {
    torch::nn::utils::clip_grad_norm_(params, cfg_.grad_norm);
    actor_opt_->step();
  } else {
    actor_opt_->zero_grad();
    st.skipped = true;
    ++skipped_;
  }
  loss = torch::Tensor();

  if (cfg_.cenet_enabled && cfg_.cenet_iterations > 0) {
    const torch::Tensor H = torch::cat(vae_h, 0), O = torch::cat(vae_t, 0);
    for (int it = 0; it < cfg_.cenet_iterations && H.size(0) > 0; ++it) {
      const CENetImpl::Out out = cenet_->forward(H, true, gen_);
      const torch::Tensor l = CENetImpl::loss(out, O, cfg_.kl_weight, &st.cenet_recon, &st.cenet_kl);
      st.cenet_loss = l.item<double>();
      cenet_opt_->zero_grad();
      if (!std::isfinite(st.cenet_loss)) break;
      l.backward();
      torch::nn::utils::clip_grad_norm_(cenet_->parameters(), 1.0);
      cenet_opt_->step();
    }
  }

  ++epoch_;
  st.epoch = epoch_;
  st.skipped_total = skipped_;
  st.mean_return = mean_of(ep_returns_);
  st.mean_length = mean_of(ep_lengths_);
  st.success_rate = mean_of(ep_success_);
  st.episodes = episodes_;
  st.lr = cfg_.lr_at(cfg_.actor_lr, epoch_ - 1);
  st.mean_step_reward = reward_sum / double(T * N);
  faults.report(&st, &diverged_total_, &nonfinite_rewards_total_);
  env_clock.add_to(&st.stages);
  st.seconds = now_s() - t0;
  st.fps = double(T * N) / std::max(1e-9, st.seconds);
  return st;
}

}  // namespace gradnav::learn
