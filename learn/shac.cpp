#include "learn/shac.h"

#include <cmath>
#include <future>

#include "core/error.h"

namespace gradnav::learn {

namespace {

void copy_params(torch::nn::Module& dst, const torch::nn::Module& src) {
  torch::NoGradGuard ng;
  auto d = dst.named_parameters(true);
  for (const auto& p : src.named_parameters(true)) d[p.key()].copy_(p.value());
}

}  // namespace

ShacTrainer::ShacTrainer(const TrainConfig& config, TrainEnv& env) : TrainerBase(config, env) {
  critic_in_ = priv_dim_ + cfg_.latent;
  init_agent([&] {
    critic_ = Critic(critic_in_, cfg_.critic_units);
    target_critic_ = Critic(critic_in_, cfg_.critic_units);
    copy_params(*target_critic_, *critic_);
    for (auto& p : target_critic_->parameters()) p.set_requires_grad(false);
  });
  rms_critic_ = RunningMeanStd(critic_in_);
  critic_opt_ = make_optimizer(critic_->parameters(), cfg_.critic_lr, cfg_.weight_decay);
  register_module("critic", critic_.ptr().get());
  register_module("target_critic", target_critic_.ptr().get());
  register_module("rms_critic", rms_critic_.ptr().get());
  register_optimizer("critic_opt", critic_opt_.get(), cfg_.critic_lr);
}

ShacTrainer::~ShacTrainer() = default;

EpochStats ShacTrainer::train_epoch() {
  Epoch ep = start_epoch();
  const int T = cfg_.horizon;
  const int64_t N = env_->num_envs();
  const double gamma = cfg_.gamma;
  const Agent& ag = *agent_;
  const torch::Tensor mc = rms_critic_->mean.clone(), vc = rms_critic_->var.clone();
  auto norm_c = [&](const torch::Tensor& x) { return cfg_.obs_rms ? RunningMeanStdImpl::normalize_with(x, mc, vc) : x; };

  torch::Tensor loss = torch::zeros({});
  torch::Tensor R = torch::zeros({N});
  torch::Tensor gk = torch::ones({N});
  std::vector<torch::Tensor> xc_buf, rew_buf, nv_buf, done_buf;
  CenetPairs vae;
  double reward_sum = 0.0;
  FaultCounter faults;

  for (int i = 0; i < T; ++i) {
    // s_t of the state the step started from (cur_ advances in next_step).
    const torch::Tensor priv_t = critic_state(cur_);
    const ActorStep s = actor_step(ep, &faults);
    const sim::StepResult& res = s.res;
    const torch::Tensor &r = s.r, &done = s.done, &a_f = s.a_f;
    const bool any_done = s.any_done;
    const torch::Tensor xc = torch::cat({priv_t, s.z}, 1);
    xc_buf.push_back(norm_c(xc).detach());
    update_stats(*rms_critic_, xc);

    torch::Tensor e_next;
    sim::ScopedTimer enc(&ep.encoder_s);
    const torch::Tensor f_next = ag.step_features(res.next, &e_next);
    const torch::Tensor e_final = final_embedding(res, done, any_done, e_next);
    enc.stop();
    const torch::Tensor f_final = torch::cat({res.final.obs.detach().to(torch::kFloat), e_final.detach()}, 1);
    const torch::Tensor hist_final = Agent::push(hist_, f_final);
    const torch::Tensor z_final = sample_latent(hist_final);
    const torch::Tensor xc_final = torch::cat({critic_state(res.final), z_final}, 1);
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
    keep_cenet_pairs(res, done, &vae);

    next_step(hist_final, f_next, e_next, res, done, any_done, a_f);
  }

  EpochStats st;
  end_rollout(ep, &st);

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
  double targets_s = 0.0;
  lap(ep, &targets_s);

  // The critic's minibatches and the actor's backward through the simulator read nothing the other writes (the
  // actor's graph holds the target critic, which moves only after both), so in a single process they run side by
  // side on the two one-thread stages' cores. The results are the same numbers as one after the other. With
  // several ranks both stages' gradient collectives must keep their order, so they stay sequential.
  double closs = 0.0;
  if (group().world_size() == 1) {
    const int threads = cfg_.num_threads;
    std::future<double> critic = std::async(std::launch::async, [this, &X, &Y, threads] {
      torch::set_num_threads(threads);  // OpenMP's thread count is per thread
      return update_critic(X, Y);
    });
    actor_update(loss, ep, &st);  // paper eq. 2, through the simulator
    closs = critic.get();
  } else {
    actor_update(loss, ep, &st);
    closs = update_critic(X, Y);
  }
  st.critic_loss = mean_across(closs);
  {
    torch::NoGradGuard ng;
    auto tp = target_critic_->named_parameters(true);
    for (const auto& p : critic_->named_parameters(true))
      tp[p.key()].mul_(cfg_.target_alpha).add_(p.value(), 1.0 - cfg_.target_alpha);
  }
  lap(ep, &st.stages.critic);  // what the critic took beyond the actor's backward
  st.stages.critic += targets_s;

  cenet_update(vae, ep, &st);

  finish_epoch(&st, ep, reward_sum, faults);
  return st;
}

double ShacTrainer::update_critic(const torch::Tensor& X, const torch::Tensor& Y) {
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
      sync_gradients(cparams);
      torch::nn::utils::clip_grad_norm_(cparams, cfg_.grad_norm);
      critic_opt_->step();
      if (it == cfg_.critic_iterations - 1) {
        closs += l.item<double>();
        ++ccount;
      }
    }
  }
  return ccount ? closs / ccount : 0.0;
}

}  // namespace gradnav::learn
