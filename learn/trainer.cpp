#include "learn/trainer.h"

#include <chrono>
#include <cmath>
#include <limits>

#include <ATen/CPUGeneratorImpl.h>

#include "learn/checkpoint_io.h"
#include "core/error.h"

namespace gradnav::learn {

namespace {

constexpr std::size_t kStatWindow = 100;  // episodes in the running means (reference AverageMeter(1, 100))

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

EnvStageClock::EnvStageClock(TrainEnv& env) : env_(env) {
  const sim::StepTimings t = env_.step_timings();
  render_ = t.render_s;
  dynamics_ = t.dynamics_s;
  collision_ = t.collision_s;
  other_ = t.other_s;
}

void EnvStageClock::add_to(StageSeconds* out) const {
  const sim::StepTimings t = env_.step_timings();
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

// ------------------------------------------------------------------------------------------------ TrainerBase

double TrainerBase::now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

TrainerBase::TrainerBase(const TrainConfig& config, TrainEnv& env)
    : cfg_(config), env_(&env), obs_dim_(env.obs_dim()), priv_dim_(env.privileged_dim()) {
  torch::set_num_threads(cfg_.num_threads);
  torch::manual_seed(cfg_.seed);
}

TrainerBase::~TrainerBase() = default;

void TrainerBase::init_agent(const std::function<void()>& before_cenet) {
  agent_ = std::make_unique<Agent>(cfg_, obs_dim_, before_cenet);
  actor_opt_ = make_optimizer(agent_->actor_parameters(), cfg_.actor_lr, cfg_.weight_decay);
  cenet_opt_ = make_optimizer(agent_->cenet->parameters(), cfg_.cenet_lr, cfg_.cenet_weight_decay);
  gen_ = at::make_generator<at::CPUGeneratorImpl>(cfg_.seed);
  for (const auto& [key, m] : agent_->modules()) register_module(key, m);
  register_optimizer("actor_opt", actor_opt_.get(), cfg_.actor_lr);
  register_optimizer("cenet_opt", cenet_opt_.get(), cfg_.cenet_lr);
  if (cfg_.aux_waypoint > 0 && agent_->visual->features) {
    aux_head_ = torch::nn::Linear(cfg_.embedding, 3);
    std::vector<torch::Tensor> params = aux_head_->parameters();
    for (auto& p : agent_->visual->fc->parameters()) {
      p.set_requires_grad(true);
      params.push_back(p);
    }
    if (cfg_.aux_backbone)
      for (auto& p : agent_->visual->features->parameters()) {
        p.set_requires_grad(true);
        params.push_back(p);
      }
    aux_opt_ = make_optimizer(params, cfg_.actor_lr, cfg_.weight_decay);
    register_module("aux_head", aux_head_.ptr().get());
    register_optimizer("aux_opt", aux_opt_.get(), cfg_.actor_lr);
  }
}

namespace {

// The rewarded waypoint in the body frame, R_WB^T (w - p_W), from the privileged columns (q_WB [w, x, y, z] at
// kQuat, w - p_W at kPrivToWaypoint): [N, 3].
torch::Tensor waypoint_in_body(const torch::Tensor& priv) {
  const torch::Tensor q = priv.slice(1, sim::obs_layout::kQuat, sim::obs_layout::kQuat + 4).to(torch::kFloat);
  const torch::Tensor v =
      priv.slice(1, sim::obs_layout::kPrivToWaypoint, sim::obs_layout::kPrivToWaypoint + 3).to(torch::kFloat);
  const torch::Tensor w = q.slice(1, 0, 1), u = q.slice(1, 1, 4);
  const torch::Tensor uv = torch::cross(u, v, 1);
  return v - 2.0 * w * uv + 2.0 * torch::cross(u, uv, 1);  // rotation by the conjugate quaternion
}

}  // namespace

void TrainerBase::keep_aux_samples() {
  if (!aux_head_ || !cur_.rgb.defined()) return;
  torch::NoGradGuard ng;
  const int64_t n = cur_.rgb.size(0), m = std::min<int64_t>(n, cfg_.aux_samples);
  const torch::Tensor rows = torch::randperm(n, gen_, torch::kLong).slice(0, 0, m);
  // A trained backbone needs the images (its features change every update); a frozen one, their features.
  const torch::Tensor img = cur_.rgb.index_select(0, rows);
  aux_x_.push_back(cfg_.aux_backbone ? img : agent_->visual->pooled(img));
  aux_y_.push_back(waypoint_in_body(cur_.privileged.index_select(0, rows)).clamp(-8.0, 8.0));
}

void TrainerBase::aux_update(EpochStats* st) {
  if (!aux_head_ || aux_x_.empty()) return;
  const torch::Tensor X = torch::cat(aux_x_, 0), Y = torch::cat(aux_y_, 0);
  aux_x_.clear();
  aux_y_.clear();
  for (int it = 0; it < cfg_.aux_iterations; ++it) {
    const torch::Tensor f = cfg_.aux_backbone ? agent_->visual->pooled(X) : X;
    const torch::Tensor l = (aux_head_->forward(agent_->visual->project(f)) - Y).pow(2).mean();
    st->aux_loss = mean_across(l.item<double>());  // the last iteration's; every rank decides on the same value
    aux_opt_->zero_grad();
    if (!std::isfinite(st->aux_loss)) return;
    (cfg_.aux_waypoint * l).backward();
    sync_gradients(aux_opt_->param_groups()[0].params());
    torch::nn::utils::clip_grad_norm_(aux_opt_->param_groups()[0].params(), cfg_.grad_norm);
    aux_opt_->step();
  }
}

std::unique_ptr<torch::optim::AdamW> TrainerBase::make_optimizer(const std::vector<torch::Tensor>& params, double lr,
                                                                 double weight_decay) const {
  return std::make_unique<torch::optim::AdamW>(
      params, torch::optim::AdamWOptions(lr).betas({cfg_.beta1, cfg_.beta2}).weight_decay(weight_decay));
}

void TrainerBase::set_env(TrainEnv& env, int schedule_epochs) {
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

void TrainerBase::set_group(std::shared_ptr<dist::Group> group) {
  if (!group) throw Error("set_group: no group");
  group_ = std::move(group);
  std::vector<torch::Tensor> all;
  for (const auto& [key, m] : modules_) {
    for (const auto& p : m->parameters()) all.push_back(p);
    for (const auto& b : m->buffers()) all.push_back(b);
  }
  dist::broadcast_tensors(*group_, all);
}

torch::Tensor TrainerBase::env_noise(int64_t dim) {
  const int64_t n = env_->num_envs();
  const int world = group_->world_size();
  const torch::Tensor all = at::normal(0.0, 1.0, {n * world, dim}, gen_, torch::TensorOptions().dtype(torch::kFloat));
  return world == 1 ? all : all.narrow(0, n * group_->rank(), n);
}

torch::Tensor TrainerBase::sample_latent(const torch::Tensor& history) {
  return agent_->sample_latent(history, agent_->use_cenet() ? env_noise(cfg_.latent) : torch::Tensor());
}

double TrainerBase::mean_across(double value) const {
  if (group_->world_size() == 1) return value;
  return dist::sum_across(*group_, {value})[0] / double(group_->world_size());
}

void TrainerBase::begin_rollout(double* encoder_s) {
  const PolicyInputs& in = agent_->inputs();
  const int64_t N = env_->num_envs();
  if (!started_) {
    cur_ = in.view(env_->reset());
    sim::ScopedTimer enc(encoder_s);
    const torch::Tensor f = agent_->step_features(cur_, &e_cur_);
    hist_ = Agent::push(agent_->new_history(N), f);
    lpf_prev_ = torch::zeros({N, 4});
    fresh_ = torch::ones({N}, torch::kBool);
    started_ = true;
  }
  env_->detach();
  // Keep the images/features of the carried observation; take the detached tensors from the env.
  const sim::Observation& o = env_->observation();
  cur_.obs = in.obs(o.obs);
  cur_.privileged = o.privileged;
  // A trained projection changed since e_cur_ was computed: recompute it (fresh graph to the new weights).
  if ((agent_->train_projection() || aux_head_) && cur_.rgb.defined()) {
    sim::ScopedTimer enc(encoder_s);
    e_cur_ = agent_->embed(cur_);
  }
}

TrainerBase::Epoch TrainerBase::start_epoch(bool rollout_without_grad) {
  Epoch ep(*env_);
  torch::set_num_threads(cfg_.num_threads);
  {
    const torch::AutoGradMode mode(!rollout_without_grad && torch::GradMode::is_enabled());
    begin_rollout(&ep.encoder_s);
  }
  apply_lr();
  ep.mean = agent_->obs_rms->mean.clone();
  ep.var = agent_->obs_rms->var.clone();
  return ep;
}

torch::Tensor TrainerBase::normalize_input(const Epoch& ep, const torch::Tensor& x) const {
  return cfg_.obs_rms ? RunningMeanStdImpl::normalize_with(x, ep.mean, ep.var) : x;
}

void TrainerBase::end_rollout(Epoch& ep, EpochStats* st) const {
  ep.env_clock.add_to(&st->stages);
  st->stages.encoder = ep.encoder_s;
  ep.t_stage = now_s();
  st->stages.policy = std::max(0.0, ep.t_stage - ep.t0 - ep.env_clock.env_seconds() - ep.encoder_s);
}

void TrainerBase::lap(Epoch& ep, double* slot) {
  const double t = now_s();
  *slot = t - ep.t_stage;
  ep.t_stage = t;
}

void TrainerBase::keep_cenet_pairs(const sim::StepResult& res, const torch::Tensor& done, CenetPairs* pairs) const {
  const torch::Tensor kept = done.logical_not();
  const torch::Tensor keep = kept.nonzero().squeeze(1);
  pairs->histories.push_back(hist_.index_select(0, keep));
  pairs->targets.push_back(res.final.obs.detach().to(torch::kFloat).index_select(0, keep));
  pairs->kept.push_back(kept);
}

double TrainerBase::lr_now(double lr0) const { return cfg_.lr_at(lr0, epoch_ - schedule_start_, schedule_length_); }

void TrainerBase::apply_lr() {
  for (const RegisteredOptimizer& o : optimizers_) set_lr(*o.opt, lr_now(o.lr0));
}

torch::Tensor TrainerBase::critic_state(const sim::Observation& o) {
  return o.privileged.to(torch::kFloat).nan_to_num(0.0, 1e3, -1e3);
}

sim::StepResult TrainerBase::env_step(const torch::Tensor& a_f) {
  sim::StepResult res = env_->step(a_f);
  res.next = agent_->inputs().view(res.next);
  res.final = agent_->inputs().view(res.final);
  return res;
}

TrainerBase::ActorStep TrainerBase::actor_step(const Epoch& ep, FaultCounter* faults) {
  keep_aux_samples();
  ActorStep s;
  s.z = sample_latent(hist_);
  s.xa = torch::cat({cur_.obs.to(torch::kFloat), s.z, e_cur_}, 1);
  Actor actor = agent_->actor;
  const torch::Tensor a = actor->sample(normalize_input(ep, s.xa), env_noise(4));
  s.a_f = agent_->filter(a, fresh_, lpf_prev_);
  s.res = env_step(s.a_f);
  s.r = s.res.reward.to(torch::kFloat);
  faults->add(s.res, s.r);
  s.done = s.res.terminated.logical_or(s.res.truncated);
  s.any_done = !s.res.finished.empty() || s.done.any().item<bool>();
  update_stats(*agent_->obs_rms, s.xa);
  return s;
}

torch::Tensor TrainerBase::final_embedding(const sim::StepResult& res, const torch::Tensor& done, bool any_done,
                                           const torch::Tensor& e_next) const {
  VisualEncoder visual = agent_->visual;
  if (!any_done || !res.final.rgb.defined() || !visual->features) return e_next;
  const torch::Tensor idx = done.nonzero().squeeze(1);
  return e_next.index_copy(0, idx, visual->forward(res.final.rgb.index_select(0, idx)));
}

void TrainerBase::next_step(const torch::Tensor& hist_cont, const torch::Tensor& f_next, const torch::Tensor& e_next,
                            const sim::StepResult& res, const torch::Tensor& done, bool any_done,
                            const torch::Tensor& a_f) {
  const int64_t N = done.size(0);
  hist_ = any_done ? torch::where(done.view({N, 1, 1}), Agent::push(agent_->new_history(N), f_next), hist_cont)
                   : hist_cont;
  for (const sim::EpisodeSummary& s : res.finished)
    epoch_episodes_.push_back({s.episode_return, double(s.length), s.success ? 1.0 : 0.0});
  e_cur_ = e_next;
  cur_ = res.next;
  fresh_ = done;
  lpf_prev_ = a_f.detach();
}

void TrainerBase::actor_update(torch::Tensor& loss_sum, Epoch& ep, EpochStats* st) {
  torch::Tensor loss = loss_sum / double(cfg_.horizon * env_->num_envs());
  loss_sum = torch::Tensor();
  st->actor_loss = mean_across(loss.item<double>());  // every rank decides on the same value
  actor_opt_->zero_grad();
  const std::vector<torch::Tensor> params = agent_->actor_parameters();
  bool ok = std::isfinite(st->actor_loss);
  if (ok) {
    loss.backward();
    sync_gradients(params);
    st->grad_norm = grad_norm(params);
    ok = std::isfinite(st->grad_norm) && st->grad_norm <= 1e6;
  }
  if (ok) {
    torch::nn::utils::clip_grad_norm_(params, cfg_.grad_norm);
    actor_opt_->step();
  } else {
    actor_opt_->zero_grad();
    st->skipped = true;
    ++skipped_;
  }
  aux_update(st);
  lap(ep, &st->stages.actor_backward);
}

void TrainerBase::cenet_update(const CenetPairs& pairs, Epoch& ep, EpochStats* st) {
  struct Lap {
    Epoch& ep;
    EpochStats* st;
    ~Lap() { TrainerBase::lap(ep, &st->stages.cenet); }
  } lap_at_exit{ep, st};
  if (!cfg_.cenet_enabled || cfg_.cenet_iterations <= 0) return;
  const torch::Tensor H = torch::cat(pairs.histories, 0), O = torch::cat(pairs.targets, 0);
  const int64_t P = H.size(0);
  const int world = group_->world_size();
  // The pairs of all ranks in one order (step, then env over all ranks): the noise of pair k is row k of one draw,
  // as in a single process with all the envs; `rows` picks this rank's.
  int64_t P_all = P;
  torch::Tensor rows;
  if (world > 1) {
    const int64_t n = env_->num_envs();
    torch::Tensor kept_all = torch::zeros({int64_t(pairs.kept.size()), n * world}, torch::kFloat);
    if (!pairs.kept.empty()) kept_all.narrow(1, n * group_->rank(), n).copy_(torch::stack(pairs.kept).to(torch::kFloat));
    std::vector<torch::Tensor> io{kept_all};
    group_->all_reduce_sum(io);
    const torch::Tensor flat = kept_all.reshape({-1});
    const torch::Tensor position = flat.cumsum(0).to(torch::kLong) - 1;  // of each kept entry
    P_all = int64_t(flat.sum().item<double>() + 0.5);
    const torch::Tensor mine = kept_all.narrow(1, n * group_->rank(), n).reshape({-1}) > 0.5;
    rows = position.view({int64_t(pairs.kept.size()), n * world}).narrow(1, n * group_->rank(), n).reshape({-1})
               .masked_select(mine);
  }
  if (P_all == 0) return;
  CENet cenet = agent_->cenet;
  const std::vector<torch::Tensor> params = cenet->parameters();
  // Each rank's gradient of its mean loss weighted by its share of the pairs: their average is the gradient of the
  // mean over all pairs.
  const double share = double(P) * double(world) / double(P_all);
  for (int it = 0; it < cfg_.cenet_iterations; ++it) {
    torch::Tensor eps = at::normal(0.0, 1.0, {P_all, cfg_.latent}, gen_, torch::TensorOptions().dtype(torch::kFloat));
    if (world > 1) eps = eps.index_select(0, rows);
    torch::Tensor l;
    double loss = 0, recon = 0, kl = 0;
    if (P > 0) {
      const CENetImpl::Out out = cenet->forward_with_noise(H, eps);
      l = CENetImpl::loss(out, O, cfg_.kl_weight, &recon, &kl);
      loss = l.item<double>();
    }
    if (world == 1) {
      st->cenet_loss = loss;
      st->cenet_recon = recon;
      st->cenet_kl = kl;
    } else {  // the means over all pairs
      const std::vector<double> s = dist::sum_across(*group_, {loss * double(P), recon * double(P), kl * double(P)});
      st->cenet_loss = s[0] / double(P_all);
      st->cenet_recon = s[1] / double(P_all);
      st->cenet_kl = s[2] / double(P_all);
    }
    cenet_opt_->zero_grad();
    if (!std::isfinite(st->cenet_loss)) break;
    if (P > 0) l.backward();
    sync_gradients(params, share);
    torch::nn::utils::clip_grad_norm_(params, 1.0);
    cenet_opt_->step();
  }
}

void TrainerBase::finish_epoch(EpochStats* st, const Epoch& ep, double reward_sum, const FaultCounter& local_faults) {
  const double t0 = ep.t0;
  const int world = group_->world_size();
  const double steps = double(cfg_.horizon) * double(env_->num_envs()) * double(world);
  FaultCounter faults = local_faults;
  std::vector<Episode> episodes;
  episodes.swap(epoch_episodes_);
  if (world > 1) {
    // Rewards and faults summed; every rank's episodes, in rank order, into every rank's statistics.
    std::vector<double> v(4 + std::size_t(world), 0.0);
    v[0] = reward_sum;
    v[1] = faults.nonfinite_state;
    v[2] = faults.speed;
    v[3] = faults.nonfinite_rewards;
    v[4 + std::size_t(group_->rank())] = double(episodes.size());
    v = dist::sum_across(*group_, v);
    reward_sum = v[0];
    faults.nonfinite_state = int(v[1]);
    faults.speed = int(v[2]);
    faults.nonfinite_rewards = int(v[3]);
    int64_t most = 0;
    for (int r = 0; r < world; ++r) most = std::max(most, int64_t(v[4 + std::size_t(r)]));
    std::vector<Episode> all;
    if (most > 0) {
      std::vector<torch::Tensor> io{torch::zeros({world, most, 3}, torch::kFloat64)};
      for (std::size_t k = 0; k < episodes.size(); ++k) {
        io[0][group_->rank()][int64_t(k)][0] = episodes[k].ret;
        io[0][group_->rank()][int64_t(k)][1] = episodes[k].length;
        io[0][group_->rank()][int64_t(k)][2] = episodes[k].success;
      }
      group_->all_reduce_sum(io);
      const torch::Tensor t = io[0].contiguous();
      for (int r = 0; r < world; ++r)
        for (int64_t k = 0; k < int64_t(v[4 + std::size_t(r)]); ++k) {
          const double* e = t[r][k].data_ptr<double>();
          all.push_back({e[0], e[1], e[2]});
        }
    }
    episodes.swap(all);
  }
  for (const Episode& e : episodes) {
    ep_returns_.push_back(e.ret);
    ep_lengths_.push_back(e.length);
    ep_success_.push_back(e.success);
    if (ep_returns_.size() > kStatWindow) {
      ep_returns_.pop_front();
      ep_lengths_.pop_front();
      ep_success_.pop_front();
    }
    ++episodes_;
  }
  ++epoch_;
  st->epoch = epoch_;
  st->skipped_total = skipped_;
  st->mean_return = mean_of(ep_returns_);
  st->mean_length = mean_of(ep_lengths_);
  st->success_rate = mean_of(ep_success_);
  st->episodes = episodes_;
  st->lr = cfg_.lr_at(cfg_.actor_lr, epoch_ - 1 - schedule_start_, schedule_length_);
  st->mean_step_reward = reward_sum / steps;
  faults.report(st, &diverged_total_, &nonfinite_rewards_total_);
  st->seconds = now_s() - t0;
  st->fps = steps / std::max(1e-9, st->seconds);
  if (!ep_returns_.empty() && st->mean_return > best_return_) best_return_ = st->mean_return;
}

// ------------------------------------------------------------------------------------------------ checkpoints

void TrainerBase::save(const std::string& path) const {
  // Collective: every rank's carry-over goes to rank 0, which alone writes the file.
  std::string mine;
  if (group_->world_size() > 1 && !group_->is_root()) {
    c10::Dict<std::string, at::Tensor> d;
    for (const auto& [key, t] : carry_records()) d.insert(key, t.detach().contiguous());
    const std::vector<char> bytes = torch::pickle_save(c10::IValue(d));
    mine.assign(bytes.begin(), bytes.end());
  }
  const std::vector<std::string> blobs = group_->gather_to_root(mine);
  if (!group_->is_root()) return;
  checkpoint::Writer w;
  for (const auto& [key, m] : modules_) w.module(key, *m);
  for (const RegisteredOptimizer& o : optimizers_) w.optimizer(o.key, *o.opt);
  w.text("algorithm", algorithm());
  w.tensor("dims", torch::tensor({obs_dim_, priv_dim_, int64_t(cfg_.embedding), int64_t(cfg_.latent),
                                  int64_t(cfg_.history)}));
  w.tensor("counters", torch::tensor({int64_t(epoch_), int64_t(skipped_), int64_t(episodes_), int64_t(started_)}));
  w.tensor("best_return", torch::tensor({best_return_}, torch::kFloat64));
  w.tensor("ep_returns", deque_tensor(ep_returns_));
  w.tensor("ep_lengths", deque_tensor(ep_lengths_));
  w.tensor("ep_success", deque_tensor(ep_success_));
  w.tensor("gen_state", gen_.get_state());
  w.tensor("fault_totals", torch::tensor({int64_t(diverged_total_), int64_t(nonfinite_rewards_total_)}));
  w.text("config_yaml", config_text_);
  w.tensor("schedule", torch::tensor({int64_t(schedule_start_), int64_t(schedule_length_)}));
  w.tensor("world_size", torch::tensor({int64_t(group_->world_size())}));
  for (const auto& [key, t] : carry_records()) w.tensor(key, t);
  // The other ranks' carry-over under "rank<r>/" (they are ranks of the same run: same keys and shapes).
  for (std::size_t r = 1; r < blobs.size(); ++r) {
    const c10::IValue v = torch::pickle_load(std::vector<char>(blobs[r].begin(), blobs[r].end()));
    for (const auto& kv : v.toGenericDict())
      w.tensor("rank" + std::to_string(r) + "/" + kv.key().toStringRef(), kv.value().toTensor());
  }
  w.save(path);
}

std::vector<std::pair<std::string, torch::Tensor>> TrainerBase::carry_records() const {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  const std::vector<at::Tensor> env_state = env_->state_tensors();
  const bool carry = started_ && !env_state.empty();
  out.emplace_back("carry", torch::tensor({int64_t(carry), int64_t(env_state.size())}));
  if (carry) {
    for (std::size_t k = 0; k < env_state.size(); ++k) out.emplace_back("env_state_" + std::to_string(k), env_state[k]);
    out.emplace_back("hist", hist_);
    out.emplace_back("e_cur", e_cur_);
    out.emplace_back("lpf_prev", lpf_prev_);
    out.emplace_back("fresh", fresh_.to(torch::kUInt8));
    if (cur_.rgb.defined()) out.emplace_back("cur_rgb", cur_.rgb);
  }
  return out;
}

void TrainerBase::load(const std::string& path) {
  checkpoint::guarded(path, [&] {
    checkpoint::Reader ar(path);
    std::string algo = "shac";  // absent in checkpoints written before BPTT and PPO saved theirs
    ar.try_text("algorithm", &algo);
    if (algo != algorithm())
      throw Error(path + ": a " + algo + " checkpoint, not one of this trainer (" + algorithm() + ")");
    ar.check_dims(obs_dim_, cfg_.embedding, cfg_.latent, cfg_.history, priv_dim_);
    for (const auto& [key, m] : modules_) ar.module(key, *m);
    for (const RegisteredOptimizer& o : optimizers_) ar.optimizer(o.key, *o.opt);
    const torch::Tensor counters = ar.tensor("counters");
    if (counters.dim() != 1 || counters.numel() < 3) throw Error(path + ": malformed checkpoint ('counters')");
    epoch_ = int(counters[0].item<int64_t>());
    skipped_ = int(counters[1].item<int64_t>());
    episodes_ = int(counters[2].item<int64_t>());
    best_return_ = ar.tensor("best_return").item<double>();
    ep_returns_ = tensor_deque(ar.tensor("ep_returns"));
    ep_lengths_ = tensor_deque(ar.tensor("ep_lengths"));
    ep_success_ = tensor_deque(ar.tensor("ep_success"));
    gen_.set_state(ar.tensor("gen_state"));
    torch::Tensor t;
    schedule_start_ = schedule_length_ = 0;  // absent in checkpoints written before set_env existed
    if (ar.try_tensor("schedule", &t) && t.numel() == 2) {
      schedule_start_ = int(t[0].item<int64_t>());
      schedule_length_ = int(t[1].item<int64_t>());
    }
    diverged_total_ = nonfinite_rewards_total_ = 0;  // absent before the fault counts existed
    if (ar.try_tensor("fault_totals", &t)) {
      if (t.dim() != 1 || t.numel() != 2) throw Error(path + ": malformed checkpoint ('fault_totals')");
      diverged_total_ = int(t[0].item<int64_t>());
      nonfinite_rewards_total_ = int(t[1].item<int64_t>());
    }
    started_ = false;
    env_restored_ = false;
    epoch_episodes_.clear();
    // This rank's carry-over: rank 0's under the plain keys, rank r's under "rank<r>/" (a checkpoint of another
    // world size has none for this rank, or another shape: the envs start afresh).
    int64_t saved_world = 1;
    if (ar.try_tensor("world_size", &t) && t.numel() == 1) saved_world = t[0].item<int64_t>();
    if (saved_world != group_->world_size() && group_->world_size() > 1) return;
    load_carry(ar, group_->is_root() ? "" : "rank" + std::to_string(group_->rank()) + "/");
  });
}

void TrainerBase::load_carry(checkpoint::Reader& ar, const std::string& prefix) {
  const std::string& path = ar.path();
  {
    const torch::Tensor carry = ar.tensor(prefix + "carry");
    if (carry.dim() != 1 || carry.numel() != 2) throw Error(path + ": malformed checkpoint ('" + prefix + "carry')");
    if (carry[0].item<int64_t>() == 0) return;
    const int64_t count = carry[1].item<int64_t>();
    if (count < 0 || count > 1024)
      throw Error(path + ": malformed checkpoint ('carry' lists " + std::to_string(count) + " env state tensors)");
    std::vector<at::Tensor> env_state(static_cast<std::size_t>(count));
    for (std::size_t k = 0; k < env_state.size(); ++k)
      env_state[k] = ar.tensor(prefix + "env_state_" + std::to_string(k));
    // The rollout carry-over, checked before the env is touched: training would index into it.
    const int64_t N = env_->num_envs();
    const torch::Tensor hist = ar.tensor(prefix + "hist"), e_cur = ar.tensor(prefix + "e_cur");
    const torch::Tensor lpf_prev = ar.tensor(prefix + "lpf_prev"), fresh = ar.tensor(prefix + "fresh");
    auto expect = [&](const torch::Tensor& x, torch::ScalarType type, std::vector<int64_t> shape, const char* key) {
      if (x.scalar_type() == type && x.sizes() == torch::IntArrayRef(shape)) return;
      throw Error(path + ": malformed checkpoint ('" + key + "' is " + c10::toString(x.scalar_type()) + " " +
                  c10::str(x.sizes()) + ", expected " + c10::toString(type) + " " +
                  c10::str(torch::IntArrayRef(shape)) + ")");
    };
    if (hist.dim() != 3 || hist.size(0) != N) return;  // saved with another num_envs: the envs start afresh
    expect(hist, torch::kFloat, {N, int64_t(cfg_.history), agent_->step_dim()}, "hist");
    expect(e_cur, torch::kFloat, {N, int64_t(cfg_.embedding)}, "e_cur");
    expect(lpf_prev, torch::kFloat, {N, 4}, "lpf_prev");
    expect(fresh, torch::kUInt8, {N}, "fresh");
    try {
      if (!env_->load_state_tensors(env_state)) return;
    } catch (const Error& e) {
      throw Error(path + ": " + e.what());
    }
    env_restored_ = true;
    hist_ = hist;
    e_cur_ = e_cur;
    lpf_prev_ = lpf_prev;
    fresh_ = fresh.to(torch::kBool);
    cur_ = agent_->inputs().view(env_->observation());
    if (!cur_.rgb.defined()) {
      torch::Tensor rgb;
      if (ar.try_tensor(prefix + "cur_rgb", &rgb)) cur_.rgb = rgb;
    }
    started_ = true;
  }
}

std::string Trainer::read_config_text(const std::string& path) {
  std::string text;
  checkpoint::guarded(path, [&] { text = checkpoint::Reader(path).text("config_yaml"); });
  return text;
}

}  // namespace gradnav::learn
