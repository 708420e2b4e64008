#include "learn/shac.h"

#include <malloc.h>

#include <chrono>
#include <cstring>
#include <cmath>
#include <filesystem>
#include <limits>

#include <ATen/CPUGeneratorImpl.h>
#include <c10/core/CPUAllocator.h>

#include "core/error.h"
#include "core/file_io.h"
#include "learn/archive_check.h"

namespace gradnav::learn {

namespace {

constexpr std::size_t kStatWindow = 100;  // episodes in the running means (reference AverageMeter(1, 100))

void copy_params(torch::nn::Module& dst, const torch::nn::Module& src) {
  torch::NoGradGuard ng;
  auto d = dst.named_parameters(true);
  for (const auto& p : src.named_parameters(true)) d[p.key()].copy_(p.value());
}

torch::Tensor push(const torch::Tensor& hist, const torch::Tensor& f) {
  return torch::cat({hist.slice(1, 1), f.unsqueeze(1)}, 1);
}

double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

void set_lr(torch::optim::Optimizer& opt, double lr) {
  for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr);
}

// Global grad norm of parameters with gradients.
double grad_norm(const std::vector<torch::Tensor>& params) {
  double s = 0.0;
  for (const auto& p : params)
    if (p.grad().defined()) s += p.grad().pow(2).sum().item<double>();
  return std::sqrt(s);
}

torch::Tensor deque_tensor(const std::deque<double>& d) {
  std::vector<double> v(d.begin(), d.end());
  return torch::tensor(v, torch::kFloat64);
}
std::deque<double> tensor_deque(const torch::Tensor& t) {
  const torch::Tensor c = t.to(torch::kFloat64).contiguous();
  return std::deque<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
}

double mean_of(const std::deque<double>& d) {
  if (d.empty()) return std::numeric_limits<double>::quiet_NaN();
  double s = 0;
  for (double x : d) s += x;
  return s / double(d.size());
}

}  // namespace

StageSeconds& StageSeconds::operator+=(const StageSeconds& o) {
  render += o.render;
  dynamics += o.dynamics;
  collision += o.collision;
  env_other += o.env_other;
  encoder += o.encoder;
  policy += o.policy;
  actor_backward += o.actor_backward;
  critic += o.critic;
  cenet += o.cenet;
  return *this;
}

namespace {
const sim::StepTimings kNoTimings;
const sim::StepTimings& timings_of(TrainEnv& env) { return env.nav() ? env.nav()->timings() : kNoTimings; }
}  // namespace

EnvStageClock::EnvStageClock(TrainEnv& env) : env_(env) {
  const sim::StepTimings& t = timings_of(env_);
  render_ = t.render_s;
  dynamics_ = t.dynamics_s;
  collision_ = t.collision_s;
  other_ = t.other_s;
}

void EnvStageClock::add_to(StageSeconds* out) const {
  const sim::StepTimings& t = timings_of(env_);
  out->render += t.render_s - render_;
  out->dynamics += t.dynamics_s - dynamics_;
  out->collision += t.collision_s - collision_;
  out->env_other += t.other_s - other_;
}

double EnvStageClock::env_seconds() const {
  StageSeconds s;
  add_to(&s);
  return s.sum();
}

void FaultCounter::add(const sim::StepResult& step, const torch::Tensor& reward) {
  for (const sim::EpisodeSummary& s : step.finished) {
    if (s.reason == sim::Termination::kNonFinite) ++nonfinite_state;
    else if (s.reason == sim::Termination::kSpeed) ++speed;
  }
  nonfinite_rewards += int(step.nonfinite_rewards);
  if (reward.defined()) nonfinite_rewards += int(torch::isfinite(reward.detach()).logical_not().sum().item<int64_t>());
}

void FaultCounter::report(EpochStats* st, int* diverged_total, int* nonfinite_rewards_total) const {
  *diverged_total += diverged();
  *nonfinite_rewards_total += nonfinite_rewards;
  st->diverged = diverged();
  st->diverged_nonfinite = nonfinite_state;
  st->diverged_speed = speed;
  st->diverged_total = *diverged_total;
  st->nonfinite_rewards = nonfinite_rewards;
  st->nonfinite_rewards_total = *nonfinite_rewards_total;
}

ShacTrainer::ShacTrainer(const TrainConfig& config, TrainEnv& env)
    : cfg_(config), env_(&env), in_(config.policy_inputs()) {
  torch::set_num_threads(cfg_.num_threads);
  torch::manual_seed(cfg_.seed);
  obs_dim_ = env.obs_dim();
  check_policy_inputs(in_, obs_dim_);
  priv_dim_ = env.privileged_dim();
  const int64_t emb = cfg_.embedding, lat = cfg_.latent;
  step_dim_ = obs_dim_ + emb;
  actor_in_ = obs_dim_ + lat + emb;
  critic_in_ = priv_dim_ + lat;
  visual_ = VisualEncoder(cfg_.task == "hover" ? std::string("none") : cfg_.backbone, emb);
  if (!cfg_.backbone_weights.empty()) visual_->load_backbone(cfg_.backbone_weights);
  actor_ = Actor(actor_in_, cfg_.actor_units, 4, cfg_.log_std_init);
  critic_ = Critic(critic_in_, cfg_.critic_units);
  target_critic_ = Critic(critic_in_, cfg_.critic_units);
  copy_params(*target_critic_, *critic_);
  for (auto& p : target_critic_->parameters()) p.set_requires_grad(false);
  cenet_ = CENet(cfg_.history, step_dim_, obs_dim_, lat, cfg_.cenet_encoder_units, cfg_.cenet_decoder_units);
  rms_actor_ = RunningMeanStd(actor_in_);
  rms_critic_ = RunningMeanStd(critic_in_);
  auto opts = [&](double lr, double wd) {
    return torch::optim::AdamWOptions(lr).betas({cfg_.beta1, cfg_.beta2}).weight_decay(wd);
  };
  // visual.train_projection: the encoder's projection fc learns with the actor (same optimizer, clip and schedule).
  std::vector<torch::Tensor> actor_params = actor_->parameters();
  if (cfg_.train_projection && visual_->features) {
    for (auto& p : visual_->fc->parameters()) {
      p.set_requires_grad(true);
      actor_params.push_back(p);
    }
  }
  actor_params_ = actor_params;
  actor_opt_ = std::make_unique<torch::optim::AdamW>(actor_params, opts(cfg_.actor_lr, cfg_.weight_decay));
  critic_opt_ = std::make_unique<torch::optim::AdamW>(critic_->parameters(), opts(cfg_.critic_lr, cfg_.weight_decay));
  cenet_opt_ =
      std::make_unique<torch::optim::AdamW>(cenet_->parameters(), opts(cfg_.cenet_lr, cfg_.cenet_weight_decay));
  gen_ = at::make_generator<at::CPUGeneratorImpl>(cfg_.seed);
}

ShacTrainer::~ShacTrainer() = default;

Policy ShacTrainer::policy() const {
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

torch::Tensor ShacTrainer::new_history(int64_t n) const { return torch::zeros({n, cfg_.history, step_dim_}); }

torch::Tensor ShacTrainer::step_features(const sim::Observation& o, torch::Tensor* e_out) {
  const int64_t n = o.obs.size(0);
  torch::Tensor e;
  if (!o.rgb.defined() || !visual_->features) e = torch::zeros({n, cfg_.embedding});
  else if (cfg_.train_projection) e = visual_->project(visual_->pooled(o.rgb));  // graph to fc
  else e = visual_->forward(o.rgb);
  if (e_out) *e_out = e;
  // The CENet history holds detached features: it is an input, not a path for the actor's gradient.
  return torch::cat({o.obs.detach().to(torch::kFloat), e.detach()}, 1);
}

void ShacTrainer::apply_lr() {
  const int e = epoch_ - schedule_start_;
  set_lr(*actor_opt_, cfg_.lr_at(cfg_.actor_lr, e, schedule_length_));
  set_lr(*critic_opt_, cfg_.lr_at(cfg_.critic_lr, e, schedule_length_));
  set_lr(*cenet_opt_, cfg_.lr_at(cfg_.cenet_lr, e, schedule_length_));
}

void ShacTrainer::set_env(TrainEnv& env, int schedule_epochs) {
  if (env.obs_dim() != obs_dim_ || env.privileged_dim() != priv_dim_)
    throw Error("set_env: the new env's observation sizes (" + std::to_string(env.obs_dim()) + ", " +
                std::to_string(env.privileged_dim()) + ") differ from the trainer's (" + std::to_string(obs_dim_) +
                ", " + std::to_string(priv_dim_) + ")");
  env_ = &env;
  started_ = false;
  schedule_start_ = epoch_;
  schedule_length_ = std::max(0, schedule_epochs);
  ep_returns_.clear();
  ep_lengths_.clear();
  ep_success_.clear();
  best_return_ = -1e300;
}

EpochStats ShacTrainer::train_epoch() {
  const double t0 = now_s();
  const EnvStageClock env_clock(*env_);
  double encoder_s = 0.0;
  const int T = cfg_.horizon;
  const int64_t N = env_->num_envs();
  const double gamma = cfg_.gamma;
  torch::set_num_threads(cfg_.num_threads);

  if (!started_) {
    cur_ = in_.view(env_->reset());
    sim::ScopedTimer enc(&encoder_s);
    torch::Tensor f = step_features(cur_, &e_cur_);
    hist_ = push(new_history(N), f);
    lpf_prev_ = torch::zeros({N, 4});
    fresh_ = torch::ones({N}, torch::kBool);
    started_ = true;
  }
  env_->detach();
  {
    // Keep the images/features of the carried observation; take the detached tensors from the env.
    const sim::Observation& o = env_->observation();
    cur_.obs = in_.obs(o.obs);
    cur_.privileged = o.privileged;
    // A trained projection changed since e_cur_ was computed: recompute it (fresh graph to the new weights).
    if (cfg_.train_projection && cur_.rgb.defined() && visual_->features)
      e_cur_ = visual_->project(visual_->pooled(cur_.rgb));
  }
  apply_lr();
  const torch::Tensor ma = rms_actor_->mean.clone(), va = rms_actor_->var.clone();
  const torch::Tensor mc = rms_critic_->mean.clone(), vc = rms_critic_->var.clone();
  auto norm_a = [&](const torch::Tensor& x) { return cfg_.obs_rms ? RunningMeanStdImpl::normalize_with(x, ma, va) : x; };
  auto norm_c = [&](const torch::Tensor& x) { return cfg_.obs_rms ? RunningMeanStdImpl::normalize_with(x, mc, vc) : x; };
  auto latent = [&](const torch::Tensor& hist) {
    torch::NoGradGuard ng;
    if (!cfg_.cenet_enabled) return torch::zeros({hist.size(0), int64_t(cfg_.latent)});
    return cenet_->forward(hist, true, gen_).z;
  };

  torch::Tensor loss = torch::zeros({});
  torch::Tensor R = torch::zeros({N});
  torch::Tensor gk = torch::ones({N});
  std::vector<torch::Tensor> xc_buf, rew_buf, nv_buf, done_buf, vae_h, vae_t;
  double reward_sum = 0.0;
  FaultCounter faults;

  for (int i = 0; i < T; ++i) {
    const torch::Tensor z = latent(hist_);
    const torch::Tensor xa = torch::cat({cur_.obs.to(torch::kFloat), z, e_cur_}, 1);
    const torch::Tensor xc = torch::cat({cur_.privileged.to(torch::kFloat).nan_to_num(0.0, 1e3, -1e3), z}, 1);
    xc_buf.push_back(norm_c(xc).detach());
    const torch::Tensor a = actor_->act(norm_a(xa), true, gen_);
    const torch::Tensor a_f = cfg_.lpf >= 1.0 ? a
                              : torch::where(fresh_.unsqueeze(1), a, cfg_.lpf * a + (1.0 - cfg_.lpf) * lpf_prev_);
    sim::StepResult res = env_->step(a_f);
    res.next = in_.view(res.next);
    res.final = in_.view(res.final);
    const torch::Tensor r = res.reward.to(torch::kFloat);
    faults.add(res, r);
    const torch::Tensor done = res.terminated.logical_or(res.truncated);
    const bool any_done = !res.finished.empty() || done.any().item<bool>();
    rms_actor_->update(xa);
    rms_critic_->update(xc);

    torch::Tensor e_next;
    sim::ScopedTimer enc(&encoder_s);
    const torch::Tensor f_next = step_features(res.next, &e_next);
    torch::Tensor e_final = e_next;
    if (any_done && res.final.rgb.defined() && visual_->features) {
      const torch::Tensor idx = done.nonzero().squeeze(1);
      e_final = e_next.index_copy(0, idx, visual_->forward(res.final.rgb.index_select(0, idx)));
    }
    enc.stop();
    const torch::Tensor f_final = torch::cat({res.final.obs.detach().to(torch::kFloat), e_final.detach()}, 1);
    const torch::Tensor hist_final = push(hist_, f_final);
    const torch::Tensor z_final = latent(hist_final);
    const torch::Tensor xc_final =
        torch::cat({res.final.privileged.to(torch::kFloat).nan_to_num(0.0, 1e3, -1e3), z_final}, 1);
    torch::Tensor v_next = target_critic_->forward(norm_c(xc_final));
    v_next = torch::where(res.terminated, torch::zeros_like(v_next), v_next);

    R = R + gk * r;
    const torch::Tensor term = -R - gamma * gk * v_next;
    if (i < T - 1) loss = loss + (term * done.to(torch::kFloat)).sum();
    else loss = loss + term.sum();
    R = torch::where(done, torch::zeros_like(R), R);
    gk = torch::where(done, torch::ones_like(gk), gk * gamma);

    rew_buf.push_back(r.detach());
    nv_buf.push_back(v_next.detach());
    done_buf.push_back(done.to(torch::kFloat));
    reward_sum += r.detach().sum().item<double>();
    const torch::Tensor keep = done.logical_not().nonzero().squeeze(1);
    vae_h.push_back(hist_.index_select(0, keep));
    vae_t.push_back(res.final.obs.detach().to(torch::kFloat).index_select(0, keep));

    torch::Tensor hist_next = hist_final;
    if (any_done) {
      const torch::Tensor hist_reset = push(new_history(N), f_next);
      hist_next = torch::where(done.view({N, 1, 1}), hist_reset, hist_final);
    }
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
  env_clock.add_to(&st.stages);
  st.stages.encoder = encoder_s;
  double t_stage = now_s();
  st.stages.policy = std::max(0.0, t_stage - t0 - env_clock.env_seconds() - encoder_s);
  const auto lap = [&t_stage](double* slot) {
    const double t = now_s();
    *slot = t - t_stage;
    t_stage = t;
  };
  // ---- actor (paper eq. 2), through the simulator
  loss = loss / double(T * N);
  st.actor_loss = loss.item<double>();
  actor_opt_->zero_grad();
  const std::vector<torch::Tensor>& aparams = actor_params_;
  bool ok = std::isfinite(st.actor_loss);
  if (ok) {
    loss.backward();
    st.grad_norm = grad_norm(aparams);
    ok = std::isfinite(st.grad_norm) && st.grad_norm <= 1e6;
  }
  if (ok) {
    torch::nn::utils::clip_grad_norm_(aparams, cfg_.grad_norm);
    actor_opt_->step();
  } else {
    actor_opt_->zero_grad();
    st.skipped = true;
    ++skipped_;
  }
  loss = torch::Tensor();
  lap(&st.stages.actor_backward);

  // ---- critic: TD(lambda) targets (reference §11.2)
  const torch::Tensor rew = torch::stack(rew_buf), nv = torch::stack(nv_buf);
  torch::Tensor dn = torch::stack(done_buf);
  dn[T - 1].fill_(1.0);
  std::vector<torch::Tensor> tgt(T);
  {
    const double lam_c = cfg_.lambda;
    torch::Tensor A = torch::zeros({N}), B = torch::zeros({N}), lam = torch::ones({N});
    for (int i = T - 1; i >= 0; --i) {
      const torch::Tensor d = dn[i];
      lam = lam * lam_c * (1 - d) + d;
      A = (1 - d) * (lam_c * gamma * A + gamma * nv[i] + ((1 - lam) / (1 - lam_c)) * rew[i]);
      B = gamma * (nv[i] * d + B * (1 - d)) + rew[i];
      tgt[i] = (1 - lam_c) * A + lam * B;
    }
  }
  const torch::Tensor X = torch::cat(xc_buf, 0), Y = torch::cat(tgt, 0);
  const int64_t rows = X.size(0);
  const int64_t bs = std::max<int64_t>(1, rows / cfg_.critic_batches);
  const std::vector<torch::Tensor> cparams = critic_->parameters();
  double closs = 0.0;
  int ccount = 0;
  for (int it = 0; it < cfg_.critic_iterations; ++it) {
    for (int b = 0; b < cfg_.critic_batches; ++b) {
      const int64_t lo = b * bs, hi = b == cfg_.critic_batches - 1 ? rows : std::min(rows, lo + bs);
      if (lo >= hi) continue;
      const torch::Tensor l = (critic_->forward(X.slice(0, lo, hi)) - Y.slice(0, lo, hi)).pow(2).mean();
      critic_opt_->zero_grad();
      l.backward();
      for (auto& p : cparams)
        if (p.grad().defined()) p.mutable_grad().nan_to_num_(0.0, 0.0, 0.0);
      torch::nn::utils::clip_grad_norm_(cparams, cfg_.grad_norm);
      critic_opt_->step();
      if (it == cfg_.critic_iterations - 1) {
        closs += l.item<double>();
        ++ccount;
      }
    }
  }
  st.critic_loss = ccount ? closs / ccount : 0.0;
  {
    torch::NoGradGuard ng;
    auto tp = target_critic_->named_parameters(true);
    for (const auto& p : critic_->named_parameters(true))
      tp[p.key()].mul_(cfg_.target_alpha).add_(p.value(), 1.0 - cfg_.target_alpha);
  }
  lap(&st.stages.critic);

  // ---- CENet
  if (cfg_.cenet_enabled && cfg_.cenet_iterations > 0) {
    const torch::Tensor H = torch::cat(vae_h, 0), O = torch::cat(vae_t, 0);
    if (H.size(0) > 0) {
      for (int it = 0; it < cfg_.cenet_iterations; ++it) {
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
  }
  lap(&st.stages.cenet);

  ++epoch_;
  st.epoch = epoch_;
  st.skipped_total = skipped_;
  st.mean_return = mean_of(ep_returns_);
  st.mean_length = mean_of(ep_lengths_);
  st.success_rate = mean_of(ep_success_);
  st.episodes = episodes_;
  st.lr = cfg_.lr_at(cfg_.actor_lr, epoch_ - 1 - schedule_start_, schedule_length_);
  st.mean_step_reward = reward_sum / double(T * N);
  faults.report(&st, &diverged_total_, &nonfinite_rewards_total_);
  st.seconds = now_s() - t0;
  st.fps = double(T * N) / std::max(1e-9, st.seconds);
  if (!ep_returns_.empty() && st.mean_return > best_return_) best_return_ = st.mean_return;
  return st;
}

torch::Tensor ShacTrainer::act_eval(const sim::Observation& obs, torch::Tensor& history) {
  return policy_act(actor_, cenet_, visual_, cfg_.obs_rms ? &rms_actor_ : nullptr, cfg_.cenet_enabled, obs.obs,
                    in_.image(obs), history, in_);
}

void ShacTrainer::export_policy(const std::string& path) {
  learn::export_policy(path, actor_, cenet_, visual_, cfg_.obs_rms ? &rms_actor_ : nullptr, cfg_.cenet_enabled,
                       obs_dim_, in_);
}

// ------------------------------------------------------------------------------------------------ checkpoints

namespace {

void put(torch::serialize::OutputArchive& ar, const std::string& key, const torch::nn::Module& m) {
  torch::serialize::OutputArchive sub;
  m.save(sub);
  ar.write(key, sub);
}
void get(torch::serialize::InputArchive& ar, const std::string& key, torch::nn::Module& m) {
  torch::serialize::InputArchive sub;
  ar.read(key, sub);
  m.load(sub);
}
// LibTorch 1.13 sizes a loaded tensor's storage from the archive's pickled table, not from the record that holds
// its bytes, so a short record gives a tensor that reads and writes past its allocation (heap corruption; found
// by fuzz/fuzz_checkpoint.cpp). Every tensor taken from a checkpoint is checked against its storage and the
// allocation behind it (malloc_usable_size: exact under ASan; with glibc a record short by less than the
// allocator's rounding passes, and then the tensor stays inside its allocation).
void check_storage(const torch::Tensor& t, const std::string& path, const std::string& what) {
  if (!t.defined() || !t.has_storage() || t.numel() == 0) return;
  const c10::Storage& s = t.storage();
  int64_t last = t.storage_offset(), bytes = 0;
  bool overflow = last < 0;
  for (int64_t d = 0; d < t.dim() && !overflow; ++d) {
    int64_t span = 0;
    overflow = t.stride(d) < 0 || __builtin_mul_overflow(t.size(d) - 1, t.stride(d), &span) ||
               __builtin_add_overflow(last, span, &last);
  }
  overflow = overflow || __builtin_add_overflow(last, int64_t(1), &last) ||
             __builtin_mul_overflow(last, int64_t(t.element_size()), &bytes);
  if (overflow || std::size_t(bytes) > s.nbytes())
    throw Error(path + ": malformed checkpoint (tensor '" + what + "' extends past its storage)");
  // A storage from LibTorch's CPU allocator (posix_memalign; the archive reader allocates records there) is one
  // whole allocation, whose usable size bounds what may be touched.
  const at::DataPtr& p = s.data_ptr();
  if (p.get() == nullptr) throw Error(path + ": malformed checkpoint (tensor '" + what + "' has no data)");
  if (p.get() != p.get_context() || p.get_deleter() != c10::GetCPUAllocator()->raw_deleter()) return;
  const std::size_t usable = malloc_usable_size(p.get());
  if (usable < s.nbytes())
    throw Error(path + ": malformed checkpoint (tensor '" + what + "' has " + std::to_string(usable) +
                " bytes of data for " + std::to_string(s.nbytes()) + ")");
}

torch::Tensor read_tensor(torch::serialize::InputArchive& ar, const std::string& key, const std::string& path) {
  torch::Tensor t;  // a fresh tensor each time: reading into one that holds archive storage cannot resize it
  ar.read(key, t);
  check_storage(t, path, key);
  return t;
}

// Shapes of a module's parameters and buffers, by name (a load must not change them: LibTorch's set_() would).
std::vector<std::pair<std::string, std::vector<int64_t>>> shapes(const torch::nn::Module& m) {
  std::vector<std::pair<std::string, std::vector<int64_t>>> out;
  for (const auto& p : m.named_parameters(true)) out.emplace_back(p.key(), p.value().sizes().vec());
  for (const auto& b : m.named_buffers(true)) out.emplace_back(b.key(), b.value().sizes().vec());
  return out;
}

// The module as loaded: same shapes as before, every tensor within its storage.
void check_loaded(const torch::nn::Module& m, const std::string& key, const std::string& path,
                  const std::vector<std::pair<std::string, std::vector<int64_t>>>& before) {
  if (shapes(m) != before) throw Error(path + ": checkpoint does not match the networks of this configuration ('" +
                                       key + "' has other parameter shapes)");
  for (const auto& p : m.named_parameters(true)) check_storage(p.value(), path, key + "." + p.key());
  for (const auto& b : m.named_buffers(true)) check_storage(b.value(), path, key + "." + b.key());
}

// AdamW's per-parameter state as loaded: the parameter's shape and dtype, within its storage.
void check_loaded(const torch::optim::AdamW& opt, const std::string& key, const std::string& path) {
  int k = 0;
  for (const auto& group : opt.param_groups()) {
    for (const torch::Tensor& param : group.params()) {
      const std::string what = key + " state " + std::to_string(k++);
      const auto it = opt.state().find(c10::guts::to_string(param.unsafeGetTensorImpl()));
      if (it == opt.state().end()) continue;
      const auto* st = dynamic_cast<const torch::optim::AdamWParamState*>(it->second.get());
      if (st == nullptr) throw Error(path + ": malformed checkpoint ('" + what + "' is not an AdamW state)");
      for (const torch::Tensor& t : {st->exp_avg(), st->exp_avg_sq(), st->max_exp_avg_sq()}) {
        if (!t.defined()) continue;
        if (t.sizes() != param.sizes() || t.scalar_type() != param.scalar_type())
          throw Error(path + ": malformed checkpoint ('" + what + "' has shape " + c10::str(t.sizes()) +
                      " for a parameter of shape " + c10::str(param.sizes()) + ")");
        check_storage(t, path, what);
      }
    }
  }
}
torch::Tensor text_tensor(const std::string& s) {
  torch::Tensor t = torch::empty({int64_t(s.size())}, torch::kUInt8);
  if (!s.empty()) std::memcpy(t.data_ptr<uint8_t>(), s.data(), s.size());
  return t;
}

}  // namespace

void ShacTrainer::save(const std::string& path) const {
  torch::serialize::OutputArchive ar;
  put(ar, "actor", *actor_);
  put(ar, "critic", *critic_);
  put(ar, "target_critic", *target_critic_);
  put(ar, "cenet", *cenet_);
  put(ar, "visual", *visual_);
  put(ar, "rms_actor", *rms_actor_);
  put(ar, "rms_critic", *rms_critic_);
  for (auto [key, opt] : {std::pair{"actor_opt", actor_opt_.get()}, {"critic_opt", critic_opt_.get()},
                          {"cenet_opt", cenet_opt_.get()}}) {
    torch::serialize::OutputArchive sub;
    opt->save(sub);
    ar.write(key, sub);
  }
  ar.write("dims", torch::tensor({obs_dim_, priv_dim_, int64_t(cfg_.embedding), int64_t(cfg_.latent),
                                  int64_t(cfg_.history)}));
  ar.write("counters", torch::tensor({int64_t(epoch_), int64_t(skipped_), int64_t(episodes_), int64_t(started_)}));
  ar.write("best_return", torch::tensor({best_return_}, torch::kFloat64));
  ar.write("ep_returns", deque_tensor(ep_returns_));
  ar.write("ep_lengths", deque_tensor(ep_lengths_));
  ar.write("ep_success", deque_tensor(ep_success_));
  ar.write("gen_state", gen_.get_state());
  ar.write("fault_totals", torch::tensor({int64_t(diverged_total_), int64_t(nonfinite_rewards_total_)}));
  ar.write("config_yaml", text_tensor(config_text_));
  ar.write("schedule", torch::tensor({int64_t(schedule_start_), int64_t(schedule_length_)}));
  const std::vector<at::Tensor> env_state = env_->state_tensors();
  const bool carry = started_ && !env_state.empty();
  ar.write("carry", torch::tensor({int64_t(carry), int64_t(env_state.size())}));
  if (carry) {
    for (std::size_t k = 0; k < env_state.size(); ++k) ar.write("env_state_" + std::to_string(k), env_state[k]);
    ar.write("hist", hist_);
    ar.write("e_cur", e_cur_);
    ar.write("lpf_prev", lpf_prev_);
    ar.write("fresh", fresh_.to(torch::kUInt8));
    if (cur_.rgb.defined()) ar.write("cur_rgb", cur_.rgb);
  }
  namespace fs = std::filesystem;
  const fs::path p(path);
  if (p.has_parent_path()) fs::create_directories(p.parent_path());
  write_file_atomic(path, [&](const std::string& tmp) {
    try {
      ar.save_to(tmp);
    } catch (const std::exception& e) {
      throw Error(path + ": cannot write checkpoint (" + e.what() + ")");
    }
  });
}

namespace {
std::string first_line(const std::string& s) { return s.substr(0, std::min(s.find('\n'), std::size_t(300))); }
}  // namespace

void ShacTrainer::load(const std::string& path) {
  if (!std::filesystem::exists(path)) throw Error(path + ": checkpoint not found");
  // Any LibTorch error (a missing key, a wrong shape, a corrupted archive) becomes one gradnav::Error naming the
  // file. A failed load may leave the trainer partly overwritten: construct a new one before retrying.
  try {
    load_impl(path);
  } catch (const gradnav::Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(path + ": not a valid gradnav checkpoint (" + first_line(e.what()) + ")");
  }
}

void ShacTrainer::load_impl(const std::string& path) {
  check_archive(path);  // LibTorch does not check the records' CRCs, and a corrupted code record can crash it
  torch::serialize::InputArchive ar;
  try {
    ar.load_from(path);
  } catch (const std::exception& e) {
    throw Error(path + ": not a gradnav checkpoint (" + std::string(e.what()).substr(0, 200) + ")");
  }
  const torch::Tensor dims = read_tensor(ar, "dims", path);
  if (dims.dim() != 1 || dims.numel() != 5) throw Error(path + ": malformed checkpoint ('dims' has " +
                                                        std::to_string(dims.numel()) + " entries, expected 5)");
  const std::vector<int64_t> want{obs_dim_, priv_dim_, int64_t(cfg_.embedding), int64_t(cfg_.latent),
                                  int64_t(cfg_.history)};
  for (std::size_t k = 0; k < want.size(); ++k)
    if (dims[int64_t(k)].item<int64_t>() != want[k])
      throw Error(path + ": checkpoint dimensions (obs, privileged, embedding, latent, history) = " +
                  c10::str(dims) + " do not match this configuration");
  try {
    for (auto [key, m] : std::initializer_list<std::pair<const char*, torch::nn::Module*>>{
             {"actor", actor_.get()}, {"critic", critic_.get()}, {"target_critic", target_critic_.get()},
             {"cenet", cenet_.get()}, {"visual", visual_.get()}, {"rms_actor", rms_actor_.get()},
             {"rms_critic", rms_critic_.get()}}) {
      const auto before = shapes(*m);
      get(ar, key, *m);
      check_loaded(*m, key, path, before);
    }
    for (auto [key, opt] : {std::pair{"actor_opt", actor_opt_.get()}, {"critic_opt", critic_opt_.get()},
                            {"cenet_opt", cenet_opt_.get()}}) {
      torch::serialize::InputArchive sub;
      ar.read(key, sub);
      opt->load(sub);
      check_loaded(*opt, key, path);
    }
  } catch (const gradnav::Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(path + ": checkpoint does not match the networks of this configuration (" +
                std::string(e.what()).substr(0, 300) + ")");
  }
  const torch::Tensor counters = read_tensor(ar, "counters", path);
  epoch_ = int(counters[0].item<int64_t>());
  skipped_ = int(counters[1].item<int64_t>());
  episodes_ = int(counters[2].item<int64_t>());
  best_return_ = read_tensor(ar, "best_return", path).item<double>();
  ep_returns_ = tensor_deque(read_tensor(ar, "ep_returns", path));
  ep_lengths_ = tensor_deque(read_tensor(ar, "ep_lengths", path));
  ep_success_ = tensor_deque(read_tensor(ar, "ep_success", path));
  gen_.set_state(read_tensor(ar, "gen_state", path));
  {
    torch::Tensor sched;  // absent in checkpoints written before set_env existed
    schedule_start_ = schedule_length_ = 0;
    if (ar.try_read("schedule", sched) && sched.numel() == 2) {
      schedule_start_ = int(sched[0].item<int64_t>());
      schedule_length_ = int(sched[1].item<int64_t>());
    }
  }
  diverged_total_ = nonfinite_rewards_total_ = 0;
  {
    torch::Tensor f;  // absent from checkpoints written before the fault counts existed
    if (ar.try_read("fault_totals", f)) {
      check_storage(f, path, "fault_totals");
      if (f.dim() != 1 || f.numel() != 2) throw Error(path + ": malformed checkpoint ('fault_totals')");
      diverged_total_ = int(f[0].item<int64_t>());
      nonfinite_rewards_total_ = int(f[1].item<int64_t>());
    }
  }
  const torch::Tensor carry = read_tensor(ar, "carry", path);
  if (carry.dim() != 1 || carry.numel() != 2) throw Error(path + ": malformed checkpoint ('carry')");
  started_ = false;
  env_restored_ = false;
  if (carry[0].item<int64_t>() != 0) {
    const int64_t count = carry[1].item<int64_t>();
    if (count < 0 || count > 1024) throw Error(path + ": malformed checkpoint ('carry' lists " +
                                               std::to_string(count) + " env state tensors)");
    std::vector<at::Tensor> env_state(static_cast<std::size_t>(count));
    for (std::size_t k = 0; k < env_state.size(); ++k)
      env_state[k] = read_tensor(ar, "env_state_" + std::to_string(k), path);
    // The rollout carry-over, checked before the env is touched: training would index into it.
    const int64_t N = env_->num_envs();
    const torch::Tensor hist = read_tensor(ar, "hist", path), e_cur = read_tensor(ar, "e_cur", path);
    const torch::Tensor lpf_prev = read_tensor(ar, "lpf_prev", path), fresh = read_tensor(ar, "fresh", path);
    auto expect = [&](const torch::Tensor& t, torch::ScalarType type, std::vector<int64_t> shape, const char* key) {
      if (t.scalar_type() == type && t.sizes() == torch::IntArrayRef(shape)) return;
      throw Error(path + ": malformed checkpoint ('" + key + "' is " + c10::toString(t.scalar_type()) + " " +
                  c10::str(t.sizes()) + ", expected " + c10::toString(type) + " " +
                  c10::str(torch::IntArrayRef(shape)) + ")");
    };
    bool restored = false;
    if (hist.dim() == 3 && hist.size(0) == N) {  // else saved with another num_envs: the envs start afresh
      expect(hist, torch::kFloat, {N, int64_t(cfg_.history), step_dim_}, "hist");
      expect(e_cur, torch::kFloat, {N, int64_t(cfg_.embedding)}, "e_cur");
      expect(lpf_prev, torch::kFloat, {N, 4}, "lpf_prev");
      expect(fresh, torch::kUInt8, {N}, "fresh");
      try {
        restored = env_->load_state_tensors(env_state);
      } catch (const Error& e) {
        throw Error(path + ": " + e.what());
      }
    }
    if (restored) {
      env_restored_ = true;
      hist_ = hist;
      e_cur_ = e_cur;
      lpf_prev_ = lpf_prev;
      fresh_ = fresh.to(torch::kBool);
      cur_ = in_.view(env_->observation());
      if (!cur_.rgb.defined()) {
        torch::Tensor rgb;
        if (ar.try_read("cur_rgb", rgb)) {
          check_storage(rgb, path, "cur_rgb");
          cur_.rgb = rgb;
        }
      }
      started_ = true;
    }
  }
}

std::string ShacTrainer::read_config_text(const std::string& path) {
  if (!std::filesystem::exists(path)) throw Error(path + ": checkpoint not found");
  check_archive(path);
  torch::serialize::InputArchive ar;
  torch::Tensor t;
  try {
    ar.load_from(path);
    ar.read("config_yaml", t);
  } catch (const std::exception& e) {
    throw Error(path + ": not a gradnav checkpoint (" + first_line(e.what()) + ")");
  }
  check_storage(t, path, "config_yaml");
  if (t.scalar_type() != torch::kUInt8 || t.dim() != 1) throw Error(path + ": malformed checkpoint ('config_yaml')");
  t = t.contiguous();
  return std::string(reinterpret_cast<const char*>(t.data_ptr<uint8_t>()), size_t(t.numel()));
}

}  // namespace gradnav::learn
