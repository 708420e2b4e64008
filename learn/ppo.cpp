#include "learn/ppo.h"

#include <chrono>
#include <cmath>
#include <limits>

#include <ATen/CPUGeneratorImpl.h>

#include "core/error.h"

namespace gradnav::learn {

namespace {

constexpr std::size_t kStatWindow = 100;
const double kLog2Pi = std::log(2.0 * M_PI);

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

PpoConfig PpoConfig::from_yaml(const yaml::Reader& root) {
  PpoConfig c;
  YAML::Node rest = YAML::Clone(root.node);
  if (root.has("ppo")) {
    const yaml::Reader p = root.child("ppo");
    p.check_keys({"clip", "entropy_coef", "value_coef", "epochs", "minibatches", "reward_scale"});
    if (p.has("clip")) c.clip = p.child("clip").as_double_in(1e-4, 1.0);
    if (p.has("entropy_coef")) c.entropy_coef = p.child("entropy_coef").as_double_in(0.0, 10.0);
    if (p.has("value_coef")) c.value_coef = p.child("value_coef").as_double_in(0.0, 100.0);
    if (p.has("epochs")) c.epochs = p.child("epochs").as_int_in(1, 1000);
    if (p.has("minibatches")) c.minibatches = p.child("minibatches").as_int_in(1, 4096);
    if (p.has("reward_scale")) c.reward_scale = p.child("reward_scale").as_double_in(1e-9, 1e9);
    rest.remove("ppo");
  }
  c.train = TrainConfig::from_yaml(yaml::Reader{rest, root.file, root.path});
  return c;
}

PpoConfig PpoConfig::load(const std::string& path) { return from_yaml(yaml::reader(path)); }

PpoConfig PpoConfig::parse(const std::string& text, const std::string& file) {
  YAML::Node node;
  try {
    node = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(file + ": " + e.what());
  }
  if (node.IsNull()) node = YAML::Node(YAML::NodeType::Map);
  return from_yaml(yaml::Reader{node, file, ""});
}

PpoTrainer::PpoTrainer(const PpoConfig& config, TrainEnv& env)
    : cfg_(config), tc_(cfg_.train), env_(env), in_(tc_.policy_inputs()) {
  torch::set_num_threads(tc_.num_threads);
  torch::manual_seed(tc_.seed);
  obs_dim_ = env.obs_dim();
  check_policy_inputs(in_, obs_dim_);
  priv_dim_ = env.privileged_dim();
  const int64_t emb = tc_.embedding, lat = tc_.latent;
  step_dim_ = obs_dim_ + emb;
  actor_in_ = obs_dim_ + lat + emb;
  critic_in_ = priv_dim_ + lat;
  visual_ = VisualEncoder(tc_.task == "hover" ? std::string("none") : tc_.backbone, emb);
  if (!tc_.backbone_weights.empty()) visual_->load_backbone(tc_.backbone_weights);
  actor_ = Actor(actor_in_, tc_.actor_units, 4, tc_.log_std_init);
  critic_ = Critic(critic_in_, tc_.critic_units);
  cenet_ = CENet(tc_.history, step_dim_, obs_dim_, lat, tc_.cenet_encoder_units, tc_.cenet_decoder_units);
  rms_actor_ = RunningMeanStd(actor_in_);
  rms_critic_ = RunningMeanStd(critic_in_);
  auto opts = [&](double lr, double wd) {
    return torch::optim::AdamWOptions(lr).betas({tc_.beta1, tc_.beta2}).weight_decay(wd);
  };
  actor_opt_ = std::make_unique<torch::optim::AdamW>(actor_->parameters(), opts(tc_.actor_lr, tc_.weight_decay));
  critic_opt_ = std::make_unique<torch::optim::AdamW>(critic_->parameters(), opts(tc_.critic_lr, tc_.weight_decay));
  cenet_opt_ = std::make_unique<torch::optim::AdamW>(cenet_->parameters(), opts(tc_.cenet_lr, tc_.cenet_weight_decay));
  gen_ = at::make_generator<at::CPUGeneratorImpl>(tc_.seed);
}

PpoTrainer::~PpoTrainer() = default;

Policy PpoTrainer::policy() const {
  Policy p;
  p.actor = actor_;
  p.cenet = cenet_;
  p.visual = visual_;
  p.obs_rms = rms_actor_;
  p.use_rms = tc_.obs_rms;
  p.use_cenet = tc_.cenet_enabled;
  p.inputs = in_;
  p.history = tc_.history;
  p.latent = tc_.latent;
  return p;
}

torch::Tensor PpoTrainer::new_history(int64_t n) const { return torch::zeros({n, tc_.history, step_dim_}); }

torch::Tensor PpoTrainer::step_features(const sim::Observation& o, torch::Tensor* e_out) {
  const int64_t n = o.obs.size(0);
  torch::Tensor e = o.rgb.defined() && visual_->features ? visual_->forward(o.rgb) : torch::zeros({n, tc_.embedding});
  if (e_out) *e_out = e;
  return torch::cat({o.obs.detach().to(torch::kFloat), e}, 1);
}

torch::Tensor PpoTrainer::act_eval(const sim::Observation& obs, torch::Tensor& history) {
  return policy_act(actor_, cenet_, visual_, tc_.obs_rms ? &rms_actor_ : nullptr, tc_.cenet_enabled, obs.obs,
                    in_.image(obs), history, in_);
}

torch::Tensor PpoTrainer::log_prob(const torch::Tensor& x, const torch::Tensor& u) {
  const torch::Tensor mu = actor_->mean(x);
  const torch::Tensor ls = actor_->log_std.expand_as(mu);
  return (-0.5 * ((u - mu) * torch::exp(-ls)).pow(2) - ls - 0.5 * kLog2Pi).sum(1);
}

PpoStats PpoTrainer::train_iteration() {
  const double t0 = now_s();
  const EnvStageClock env_clock(env_);
  const int T = tc_.horizon;
  const int64_t N = env_.num_envs();
  const double gamma = tc_.gamma, lam = tc_.lambda;
  torch::set_num_threads(tc_.num_threads);
  set_lr(*actor_opt_, tc_.lr_at(tc_.actor_lr, iteration_));
  set_lr(*critic_opt_, tc_.lr_at(tc_.critic_lr, iteration_));
  set_lr(*cenet_opt_, tc_.lr_at(tc_.cenet_lr, iteration_));
  const torch::Tensor ma = rms_actor_->mean.clone(), va = rms_actor_->var.clone();
  const torch::Tensor mc = rms_critic_->mean.clone(), vc = rms_critic_->var.clone();
  auto norm_a = [&](const torch::Tensor& x) { return tc_.obs_rms ? RunningMeanStdImpl::normalize_with(x, ma, va) : x; };
  auto norm_c = [&](const torch::Tensor& x) { return tc_.obs_rms ? RunningMeanStdImpl::normalize_with(x, mc, vc) : x; };
  auto latent = [&](const torch::Tensor& hist) {
    if (!tc_.cenet_enabled) return torch::zeros({hist.size(0), int64_t(tc_.latent)});
    return cenet_->forward(hist, true, gen_).z;
  };
  auto priv = [](const sim::Observation& o) { return o.privileged.to(torch::kFloat).nan_to_num(0.0, 1e3, -1e3); };

  std::vector<torch::Tensor> xa_buf, xc_buf, u_buf, lp_buf, v_buf, r_buf, d_buf, vae_h, vae_t;
  double reward_sum = 0.0;
  FaultCounter faults;
  torch::Tensor v_last;
  {
    // ---- rollout without simulator gradients
    torch::NoGradGuard ng;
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
    for (int i = 0; i < T; ++i) {
      const torch::Tensor z = latent(hist_);
      const torch::Tensor xa = torch::cat({cur_.obs.to(torch::kFloat), z, e_cur_}, 1);
      const torch::Tensor xc = torch::cat({priv(cur_), z}, 1);
      const torch::Tensor xa_n = norm_a(xa), xc_n = norm_c(xc);
      const torch::Tensor mu = actor_->mean(xa_n);
      const torch::Tensor u = mu + torch::exp(actor_->log_std) * at::randn(mu.sizes(), gen_);
      const torch::Tensor a = torch::tanh(u);
      const torch::Tensor a_f = tc_.lpf >= 1.0
                                    ? a
                                    : torch::where(fresh_.unsqueeze(1), a, tc_.lpf * a + (1.0 - tc_.lpf) * lpf_prev_);
      sim::StepResult res = env_.step(a_f);
      res.next = in_.view(res.next);
      res.final = in_.view(res.final);
      torch::Tensor r = res.reward.to(torch::kFloat) * cfg_.reward_scale;
      faults.add(res, r);
      const torch::Tensor done = res.terminated.logical_or(res.truncated);
      const bool any_done = !res.finished.empty() || done.any().item<bool>();
      rms_actor_->update(xa);
      rms_critic_->update(xc);
      reward_sum += res.reward.to(torch::kDouble).sum().item<double>();

      torch::Tensor e_next;
      const torch::Tensor f_next = step_features(res.next, &e_next);
      torch::Tensor e_final = e_next;
      if (any_done && res.final.rgb.defined() && visual_->features) {
        const torch::Tensor idx = done.nonzero().squeeze(1);
        e_final = e_next.index_copy(0, idx, visual_->forward(res.final.rgb.index_select(0, idx)));
      }
      const torch::Tensor hist_final = push(hist_, torch::cat({res.final.obs.to(torch::kFloat), e_final}, 1));
      const torch::Tensor trunc_only = res.truncated.logical_and(res.terminated.logical_not());
      if (trunc_only.any().item<bool>()) {
        // A time-out is not a failure: bootstrap from the pre-reset state's value.
        const torch::Tensor v_final = critic_->forward(norm_c(torch::cat({priv(res.final), latent(hist_final)}, 1)));
        r = r + gamma * torch::where(trunc_only, v_final, torch::zeros_like(v_final));
      }
      xa_buf.push_back(xa_n);
      xc_buf.push_back(xc_n);
      u_buf.push_back(u);
      lp_buf.push_back(log_prob(xa_n, u));
      v_buf.push_back(critic_->forward(xc_n));
      r_buf.push_back(r);
      d_buf.push_back(done.to(torch::kFloat));
      const torch::Tensor keep = done.logical_not().nonzero().squeeze(1);
      vae_h.push_back(hist_.index_select(0, keep));
      vae_t.push_back(res.final.obs.to(torch::kFloat).index_select(0, keep));

      torch::Tensor hist_next = hist_final;
      if (any_done) hist_next = torch::where(done.view({N, 1, 1}), push(new_history(N), f_next), hist_final);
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
      lpf_prev_ = a_f;
    }
    v_last = critic_->forward(norm_c(torch::cat({priv(cur_), latent(hist_)}, 1)));
  }

  // ---- GAE
  std::vector<torch::Tensor> adv(T);
  {
    torch::Tensor A = torch::zeros({N});
    for (int t = T - 1; t >= 0; --t) {
      const torch::Tensor nd = 1.0 - d_buf[t];
      const torch::Tensor v_next = t == T - 1 ? v_last : v_buf[t + 1];
      const torch::Tensor delta = r_buf[t] + gamma * v_next * nd - v_buf[t];
      A = delta + gamma * lam * nd * A;
      adv[t] = A;
    }
  }
  const torch::Tensor X = torch::cat(xa_buf), XC = torch::cat(xc_buf), U = torch::cat(u_buf);
  const torch::Tensor LP = torch::cat(lp_buf), ADV = torch::cat(adv), RET = ADV + torch::cat(v_buf);
  const int64_t B = X.size(0);
  const int64_t mb = std::max<int64_t>(2, B / cfg_.minibatches);

  // ---- clipped-surrogate updates
  PpoStats ps;
  EpochStats& st = ps.base;
  const std::vector<torch::Tensor> aparams = actor_->parameters(), cparams = critic_->parameters();
  for (int ep = 0; ep < cfg_.epochs; ++ep) {
    const torch::Tensor perm = torch::randperm(B, gen_, torch::TensorOptions().dtype(torch::kLong));
    double pl_sum = 0, vl_sum = 0, kl_sum = 0, cf_sum = 0, ent_sum = 0;
    int count = 0;
    for (int64_t lo = 0; lo + 1 < B; lo += mb) {
      const torch::Tensor idx = perm.slice(0, lo, std::min(B, lo + mb));
      const torch::Tensor x = X.index_select(0, idx), u = U.index_select(0, idx), lp_old = LP.index_select(0, idx);
      torch::Tensor a = ADV.index_select(0, idx);
      a = (a - a.mean()) / (a.std() + 1e-8);
      const torch::Tensor lp = log_prob(x, u);
      const torch::Tensor ratio = torch::exp(lp - lp_old);
      const torch::Tensor surr =
          -torch::min(ratio * a, torch::clamp(ratio, 1.0 - cfg_.clip, 1.0 + cfg_.clip) * a).mean();
      const torch::Tensor entropy = (0.5 + 0.5 * kLog2Pi + actor_->log_std).sum();
      const torch::Tensor vloss = (critic_->forward(XC.index_select(0, idx)) - RET.index_select(0, idx)).pow(2).mean();
      const torch::Tensor loss = surr - cfg_.entropy_coef * entropy + cfg_.value_coef * vloss;
      actor_opt_->zero_grad();
      critic_opt_->zero_grad();
      if (!std::isfinite(loss.item<double>())) {
        st.skipped = true;
        continue;
      }
      loss.backward();
      torch::nn::utils::clip_grad_norm_(aparams, tc_.grad_norm);
      torch::nn::utils::clip_grad_norm_(cparams, tc_.grad_norm);
      actor_opt_->step();
      critic_opt_->step();
      {
        torch::NoGradGuard ng;
        pl_sum += surr.item<double>();
        vl_sum += vloss.item<double>();
        ent_sum += entropy.item<double>();
        kl_sum += (lp_old - lp).mean().item<double>();
        cf_sum += ((ratio - 1.0).abs() > cfg_.clip).to(torch::kFloat).mean().item<double>();
      }
      ++count;
    }
    if (ep == cfg_.epochs - 1 && count > 0) {
      st.actor_loss = pl_sum / count;
      st.critic_loss = vl_sum / count;
      ps.entropy = ent_sum / count;
      ps.approx_kl = kl_sum / count;
      ps.clip_fraction = cf_sum / count;
    }
  }

  // ---- CENet (as SHAC)
  if (tc_.cenet_enabled && tc_.cenet_iterations > 0) {
    const torch::Tensor H = torch::cat(vae_h, 0), O = torch::cat(vae_t, 0);
    for (int it = 0; it < tc_.cenet_iterations && H.size(0) > 0; ++it) {
      const CENetImpl::Out out = cenet_->forward(H, true, gen_);
      const torch::Tensor l = CENetImpl::loss(out, O, tc_.kl_weight, &st.cenet_recon, &st.cenet_kl);
      st.cenet_loss = l.item<double>();
      cenet_opt_->zero_grad();
      if (!std::isfinite(st.cenet_loss)) break;
      l.backward();
      torch::nn::utils::clip_grad_norm_(cenet_->parameters(), 1.0);
      cenet_opt_->step();
    }
  }

  ++iteration_;
  st.epoch = iteration_;
  st.mean_return = mean_of(ep_returns_);
  st.mean_length = mean_of(ep_lengths_);
  st.success_rate = mean_of(ep_success_);
  st.episodes = episodes_;
  st.lr = tc_.lr_at(tc_.actor_lr, iteration_ - 1);
  st.mean_step_reward = reward_sum / double(T * N);
  faults.report(&st, &diverged_total_, &nonfinite_rewards_total_);
  env_clock.add_to(&st.stages);
  st.seconds = now_s() - t0;
  st.fps = double(T * N) / std::max(1e-9, st.seconds);
  return ps;
}

}  // namespace gradnav::learn
