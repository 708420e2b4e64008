// The interface every training algorithm implements - GRaD-Nav/SHAC (learn/shac.h), BPTT (learn/bptt.h), PPO
// (learn/ppo.h) - and the state they share. The training loop (learn/train_loop.h), the evaluation
// (learn/evaluate.h, through agent()) and the experiment programs see only Trainer.
//
// Contract of every Trainer (tests/learn/test_trainer_contract.cpp runs it over all three):
//   train_epoch()  one update from one rollout of `horizon` steps of every env, continuing from the previous
//                  epoch's end states; epoch() counts them. The actor's input is the agent's (learn/agent.h).
//   save / load    a checkpoint holds every network, optimizer, statistic and RNG state, the rollout carry-over
//                  and (where the env supports it) the env state, so load + train_epoch continues exactly as the
//                  uninterrupted run would. A checkpoint of another algorithm or other dimensions is refused
//                  with a gradnav::Error naming the file; a failed load may leave the trainer partly overwritten.
//   set_env        continues on another env (the paper's curriculum, Sec. III-C.5): the next epoch restarts the
//                  rollouts from env.reset(); networks, optimizers, normalizers and the epoch count are kept; the
//                  learning-rate schedule restarts at its initial value and runs over `schedule_epochs` epochs
//                  from here (0 = max_epochs); the episode statistics start afresh. The env must have the same
//                  observation sizes (gradnav::Error otherwise) and outlive its use; num_envs may differ.
//   set_group      data-parallel training (learn/distributed.h, docs/distributed.md): called on every rank right
//                  after construction, with the env this rank's share (make_env(cfg, rank, world)); rank 0's
//                  networks are broadcast. Then train_epoch, save and load are collective (every rank calls them
//                  in the same order): gradients of actor, critic and CENet are averaged, the normalizers' and the
//                  episode statistics combined, so every rank holds the same networks and statistics; the sampling
//                  noise is drawn for all ranks' envs and sliced, so a run's updates do not depend on how its envs
//                  are split (up to float summation order, given envs whose streams do not either: HoverEnv).
//                  save writes the file on rank 0 only, with every rank's rollout carry-over; load (the same file
//                  on every rank) restores each rank's own.
// Determinism: given the config (seeds) and thread count, the same sequence of updates.
#pragma once

#include <deque>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "learn/agent.h"
#include "learn/distributed.h"
#include "learn/train_config.h"
#include "learn/train_env.h"

namespace gradnav::learn {

namespace checkpoint {
class Reader;
}

// Where an epoch's wall time goes, seconds. The env stages are sim/step_timer.h's; the rest are the trainer's own.
// BPTT and PPO fill the env stages only.
struct StageSeconds {
  double render = 0, dynamics = 0, collision = 0, env_other = 0;  // inside env.step (and reset)
  double encoder = 0;         // visual encoder forward on each step's images
  double policy = 0;          // the rest of the rollout: actor and CENet forward, target values, bookkeeping
  double actor_backward = 0;  // backward through the T simulator steps, clipping, optimizer step
  double critic = 0;          // TD(lambda) targets and the critic minibatch updates (in a single process what they
                              // took beyond the actor backward they run beside)
  double cenet = 0;           // the CENet update
  double sum() const {
    return render + dynamics + collision + env_other + encoder + policy + actor_backward + critic + cenet;
  }
  StageSeconds& operator+=(const StageSeconds& o);
};

// Measures the env stages of a stretch of training from the env's own step timings (nothing for an env
// without them).
class EnvStageClock {
 public:
  explicit EnvStageClock(TrainEnv& env);
  void add_to(StageSeconds* out) const;  // the env stages since construction
  double env_seconds() const;             // their sum

 private:
  TrainEnv& env_;
  double render_, dynamics_, collision_, other_;
};

struct EpochStats {
  int epoch = 0;                 // 1-based after the epoch
  double actor_loss = 0, critic_loss = 0, cenet_loss = 0, cenet_recon = 0, cenet_kl = 0;
  double grad_norm = 0;          // actor, before clipping
  bool skipped = false;          // actor update skipped by the NaN/Inf guard
  int skipped_total = 0;
  double mean_return = 0;        // over the last 100 finished episodes (NaN before the first)
  double mean_length = 0;
  double success_rate = 0;
  int episodes = 0;              // finished so far
  double lr = 0;                 // actor lr this epoch
  double seconds = 0;            // wall time of the epoch
  StageSeconds stages;           // where it went
  double fps = 0;                // env steps (N x T) per second
  double mean_step_reward = 0;   // this epoch's rollout
  double aux_loss = 0;           // auxiliary waypoint loss (visual.aux_waypoint; 0 when off), m^2 per coordinate
  // Numerical faults of this epoch's rollout. A diverged env -- its state became NaN/Inf or faster than the env's
  // termination.max_speed (sim::Termination::kNonFinite, kSpeed) -- is terminated and reset by the env and counted
  // here; a NaN/Inf reward (replaced by 0 by NavEnv, or reaching the actor loss, which the guard then skips) is
  // counted per env step. The totals run since the start of training (checkpointed).
  int diverged = 0;              // = diverged_nonfinite + diverged_speed
  int diverged_nonfinite = 0, diverged_speed = 0;
  int diverged_total = 0;
  int nonfinite_rewards = 0;
  int nonfinite_rewards_total = 0;
};

// Tallies the numerical faults of a rollout step by step (EpochStats::diverged, nonfinite_rewards); shared by the
// SHAC, BPTT and PPO trainers.
struct FaultCounter {
  int nonfinite_state = 0, speed = 0, nonfinite_rewards = 0;
  // `reward`: the step's reward as the trainer uses it (NaN/Inf there is counted besides what the env reported).
  void add(const sim::StepResult& step, const torch::Tensor& reward);
  int diverged() const { return nonfinite_state + speed; }
  // Fills the epoch fields of `st` and adds to the running totals.
  void report(EpochStats* st, int* diverged_total, int* nonfinite_rewards_total) const;
};

class Trainer {
 public:
  virtual ~Trainer() = default;
  virtual EpochStats train_epoch() = 0;
  virtual int epoch() const = 0;
  virtual const Agent& agent() const = 0;
  virtual const TrainConfig& config() const = 0;
  virtual TrainEnv& env() = 0;
  virtual void set_env(TrainEnv& env, int schedule_epochs = 0) = 0;
  // Atomic write (temp file + rename); the config text (set_config_text) is stored too.
  virtual void save(const std::string& path) const = 0;
  virtual void load(const std::string& path) = 0;
  virtual void set_config_text(const std::string& text) = 0;
  // The highest 100-episode mean return seen since the start (or the last set_env); -1e300 before any.
  virtual double best_mean_return() const = 0;
  // After load(): whether the checkpoint's env state was restored (false: none saved, or saved by an env of
  // another shape; the envs then start afresh).
  virtual bool env_state_restored() const = 0;
  // "shac", "bptt" or "ppo" (stored in checkpoints).
  virtual const char* algorithm() const = 0;
  virtual void set_group(std::shared_ptr<dist::Group> group) = 0;
  virtual dist::Group& group() const = 0;
  // Env steps of one epoch over all ranks.
  int64_t samples_per_epoch() { return int64_t(config().horizon) * env().num_envs() * group().world_size(); }

  // The YAML text stored in a checkpoint file of any trainer.
  static std::string read_config_text(const std::string& path);
};

// What the three trainers share: the agent and its optimizers, the rollout carry-over, the episode statistics,
// the learning-rate schedule, the CENet update and the checkpoint format (learn/checkpoint_io.h). An algorithm
// adds its own networks (register_module / register_optimizer make them part of checkpoints and the schedule)
// and implements train_epoch from the protected pieces.
class TrainerBase : public Trainer {
 public:
  int epoch() const override { return epoch_; }
  const Agent& agent() const override { return *agent_; }
  const TrainConfig& config() const override { return cfg_; }
  TrainEnv& env() override { return *env_; }
  void set_env(TrainEnv& env, int schedule_epochs = 0) override;
  void save(const std::string& path) const override;
  void load(const std::string& path) override;
  void set_config_text(const std::string& text) override { config_text_ = text; }
  double best_mean_return() const override { return best_return_; }
  bool env_state_restored() const override { return env_restored_; }
  void set_group(std::shared_ptr<dist::Group> group) override;
  dist::Group& group() const override { return *group_; }

 protected:
  // Seeds LibTorch (config.seed, num_threads); the derived constructor then calls init_agent.
  TrainerBase(const TrainConfig& config, TrainEnv& env);
  ~TrainerBase() override;
  // Builds the agent (`before_cenet` builds the algorithm's critic: learn/agent.h has why), the actor and CENet
  // optimizers and the sampling generator.
  void init_agent(const std::function<void()>& before_cenet = {});
  void register_module(const std::string& key, torch::nn::Module* m) { modules_.emplace_back(key, m); }
  // An optimizer whose learning rate follows the schedule from base rate lr0.
  void register_optimizer(const std::string& key, torch::optim::AdamW* opt, double lr0) {
    optimizers_.push_back({key, opt, lr0});
  }
  std::unique_ptr<torch::optim::AdamW> make_optimizer(const std::vector<torch::Tensor>& params, double lr,
                                                      double weight_decay) const;

  // ---- pieces of an epoch
  // An epoch's clocks and the snapshot of the actor-input statistics its rollout normalizes with (the live
  // statistics keep updating with every step, reference §4.6).
  struct Epoch {
    explicit Epoch(TrainEnv& env) : t0(now_s()), env_clock(env) {}
    double t0;
    EnvStageClock env_clock;
    double encoder_s = 0.0;  // visual encoder time (the rollout adds its own)
    double t_stage = 0.0;    // start of the current learner stage (lap)
    torch::Tensor mean, var;
  };
  // LibTorch's thread count, the rollout started or continued (begin_rollout; without autograd when
  // `rollout_without_grad`), this epoch's learning rates, the statistics snapshot.
  Epoch start_epoch(bool rollout_without_grad = false);
  // [o, z, e] normalized with the epoch's snapshot (unchanged with obs_rms off).
  torch::Tensor normalize_input(const Epoch& ep, const torch::Tensor& x) const;
  // After the rollout: the env stages, the encoder and the rest of the rollout (policy) into st->stages; starts
  // the learner's stage clock.
  void end_rollout(Epoch& ep, EpochStats* st) const;
  // The time since the last lap (or end_rollout) into *slot.
  static void lap(Epoch& ep, double* slot);
  // Starts (first epoch, after set_env or a resume without env state) or continues the rollout: cur_, hist_,
  // e_cur_, lpf_prev_, fresh_ ready; the env detached. Encoder time goes to *encoder_s.
  void begin_rollout(double* encoder_s);
  void apply_lr();
  double lr_now(double lr0) const;  // the schedule's rate for this epoch
  // The critic's s_t [N, privileged] float, NaN/Inf of a diverged env clamped (it is reset by the env anyway).
  static torch::Tensor critic_state(const sim::Observation& o);
  // env.step(a_f) with the policy's view of the observations.
  sim::StepResult env_step(const torch::Tensor& a_f);
  // Standard-normal noise [N, dim] for this rank's N envs from gen_: drawn for all ranks' envs (every rank draws
  // the same) and sliced, so a sample does not depend on how the envs are split across ranks.
  torch::Tensor env_noise(int64_t dim);
  // z ~ CENet(history) for this rank's envs with env_noise (zeros, and no draw, with CENet off).
  torch::Tensor sample_latent(const torch::Tensor& history);
  // ---- the collectives of an update (identities on a single process; learn/distributed.h)
  void sync_gradients(const std::vector<torch::Tensor>& params, double weight = 1.0) {
    dist::average_gradients(*group_, params, weight);
  }
  void update_stats(RunningMeanStdImpl& rms, const torch::Tensor& x) { dist::update_running_stats(*group_, rms, x); }
  // The mean over ranks of a per-rank mean (equal weights), exactly `value` on a single process.
  double mean_across(double value) const;
  // One step of the stochastic actor from the carried state: z ~ CENet(H_t), a = tanh(mu + sigma eps) on the
  // normalized [o, z, e], filtered, env.step; the actor-input statistics updated, the faults counted.
  struct ActorStep {
    torch::Tensor z, xa, a_f;  // latent, actor input (raw), the filtered action sent to the env
    sim::StepResult res;       // in the policy's view
    torch::Tensor r, done;     // reward [N] float, terminated or truncated [N] bool
    bool any_done = false;
  };
  ActorStep actor_step(const Epoch& ep, FaultCounter* faults);
  // e of the pre-reset observation res.final: e_next except for the envs that ended (done).
  torch::Tensor final_embedding(const sim::StepResult& res, const torch::Tensor& done, bool any_done,
                                const torch::Tensor& e_next) const;
  // The end of a rollout step: the finished episodes into the statistics, and the carry-over to the next step -
  // the history `hist_cont` (an env whose episode ended restarts from [f_next]), e_next, res.next, the filter.
  void next_step(const torch::Tensor& hist_cont, const torch::Tensor& f_next, const torch::Tensor& e_next,
                 const sim::StepResult& res, const torch::Tensor& done, bool any_done, const torch::Tensor& a_f);
  // Backward of loss_sum / (horizon N), grad-norm clip, step; skipped (st->skipped) when the loss or gradient is
  // NaN/Inf or the norm exceeds 1e6; then the auxiliary waypoint update when it is on (st->aux_loss). Fills
  // actor_loss, grad_norm and the actor_backward stage.
  void actor_update(torch::Tensor& loss_sum, Epoch& ep, EpochStats* st);
  // visual.aux_waypoint: keeps aux_samples random envs' (pooled image features, waypoint in B) of the carried
  // observation (actor_step calls it), and after the rollout one AdamW step of the head and the projection on
  // aux_waypoint x MSE over them.
  void keep_aux_samples();
  void aux_update(EpochStats* st);
  // The CENet's training pairs of a rollout: per step, (H_t, o_{t+1}) of the envs that did not end at t.
  struct CenetPairs {
    std::vector<torch::Tensor> histories, targets, kept;  // kept: bool [N] per step
  };
  // `cenet.iterations` AdamW steps on MSE(decoder(z), o_{t+1}) + beta KL over the pairs of all ranks (each rank's
  // gradient weighted by its share of the pairs); the cenet stage.
  void cenet_update(const CenetPairs& pairs, Epoch& ep, EpochStats* st);
  void keep_cenet_pairs(const sim::StepResult& res, const torch::Tensor& done, CenetPairs* pairs) const;
  // Counters, episode statistics (all ranks' episodes), lr, faults and reward (summed over ranks), seconds and fps.
  void finish_epoch(EpochStats* st, const Epoch& ep, double reward_sum, const FaultCounter& faults);
  static double now_s();

  TrainConfig cfg_;
  TrainEnv* env_;
  int64_t obs_dim_, priv_dim_;
  std::unique_ptr<Agent> agent_;
  std::unique_ptr<torch::optim::AdamW> actor_opt_, cenet_opt_;
  // The auxiliary waypoint loss (visual.aux_waypoint > 0): a head e_t -> next waypoint in B, its optimizer (the
  // head and the projection), and this epoch's (pooled features, target) samples.
  torch::nn::Linear aux_head_{nullptr};
  std::unique_ptr<torch::optim::AdamW> aux_opt_;
  std::vector<torch::Tensor> aux_x_, aux_y_;
  at::Generator gen_;
  // Rollout carry-over between epochs.
  torch::Tensor hist_, e_cur_, lpf_prev_, fresh_;
  sim::Observation cur_;
  bool started_ = false;
  int epoch_ = 0, skipped_ = 0;

 private:
  struct RegisteredOptimizer {
    std::string key;
    torch::optim::AdamW* opt;
    double lr0;
  };
  // This rank's rollout carry-over as checkpoint records; load_carry reads them back under `prefix`.
  std::vector<std::pair<std::string, torch::Tensor>> carry_records() const;
  void load_carry(checkpoint::Reader& ar, const std::string& prefix);
  struct Episode {
    double ret, length, success;
  };
  std::vector<std::pair<std::string, torch::nn::Module*>> modules_;
  std::vector<RegisteredOptimizer> optimizers_;
  int schedule_start_ = 0, schedule_length_ = 0;  // lr schedule: epochs since its (re)start, its length (0 = max)
  int episodes_ = 0;
  int diverged_total_ = 0, nonfinite_rewards_total_ = 0;
  bool env_restored_ = false;
  double best_return_ = -1e300;
  std::deque<double> ep_returns_, ep_lengths_, ep_success_;
  std::vector<Episode> epoch_episodes_;  // this rank's episodes finished in the current epoch
  std::shared_ptr<dist::Group> group_ = dist::single_process_group();
  std::string config_text_;
};

}  // namespace gradnav::learn
