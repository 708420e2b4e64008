// Configuration of a GRaD-Nav (SHAC) training run, read from YAML (experiments/configs/*.yaml). Every key is
// optional (defaults below: the CPU-sized default; `experiments/configs/paper.yaml` has the paper's table);
// unknown keys are rejected and bad values raise gradnav::Error naming the file and key.
//
//   seed: 1                  # network init, policy/CENet sampling (the env has its own env.seed)
//   num_threads: 2           # LibTorch intra-op threads (results are deterministic for a given seed + count)
//   max_epochs: 200          # SHAC epochs (one actor update + critic iterations + one CENet update each)
//   horizon: 32              # steps per rollout (short-horizon BPTT), continuing from the last epoch's states
//   gamma: 0.99
//   lambda: 0.95             # TD(lambda) critic targets
//   lpf: 0.5                 # trainer low-pass filter on actions, a = lpf u + (1 - lpf) stopgrad(a_prev); 1 = off
//   obs_rms: true            # running mean/std normalization of actor and critic inputs
//   save_interval: 50        # epochs between periodic checkpoints (0 = none)
//   actor:  {units: [512, 256, 128], lr: 1e-4, log_std_init: -1.0}
//   critic: {units: [512, 256, 128], lr: 1e-4, iterations: 16, num_batch: 4, target_alpha: 0.2}
//   cenet:  {enabled: true, history: 5, latent: 16, encoder_units: [256, 256, 256],
//            decoder_units: [32, 64, 128, 256], kl_weight: 1.0, lr: 5e-4, weight_decay: 1e-2, iterations: 1}
//   visual: {backbone: small_cnn, weights: "", embedding: 24, train_projection: false, input: rgb}
//                            # backbone: small_cnn | small_cnn_global | squeezenet | none (e_t = 0: the paper's
//                            # "w/o visual obs." ablation). train_projection: the 512 -> embedding projection
//                            # learns with the actor (SHAC's gradient through e_t; the backbone stays frozen);
//                            # false = frozen random as in the authors' code. input: rgb | depth (the env's depth /
//                            # render.depth_max, replicated to 3 channels, into the same backbone: "w/o RGB; w/ depth")
//                            # aux_waypoint: w > 0 trains the projection (and a 3-unit head on e_t, training only)
//                            # to predict the next waypoint in the body frame from the image, loss w x MSE (m^2),
//                            # on aux_samples envs per rollout step (default 8), aux_iterations (4) AdamW steps
//                            # per epoch; deployment still sees only the
//                            # image and o_t. The privileged waypoint is the label, as the critic's s_t is.
//                            # aux_backbone: true lets the same loss train the conv backbone too (a random
//                            # backbone cannot localize the gate; the actor's gradient never reaches it).
//   observation: {velocity: true}   # false: o_t's velocity columns are zeroed wherever the actor and CENet see
//                            # them ("w/o velocity"); the critic's s_t keeps them. learn/policy_inputs.h
//                            # (cenet.enabled: false is the "w/o CENet" ablation: z_t = 0)
//   optim:  {betas: [0.7, 0.95], weight_decay: 5e-3, grad_norm: 1.0, lr_schedule: cosine, lr_min: 1e-5}
//                            # lr_schedule: cosine | linear | constant, applied to all optimizers per epoch
//   eval:   {num_envs: 10, seeds: [1000, 2000, 3000]}
//                            # the reported evaluation (learn/evaluate.h): num_envs drones on each seed's starts
//                            # and dynamics, pooled (k/30). `seed: N` is the one-seed form. Evaluation seeds must
//                            # differ from the training env's seed and from validation.seed.
//   validation: {interval: 0, num_envs: 10, seed: 77}
//                            # model selection (task nav): every `interval` epochs and at the last (0 = off), the
//                            # deterministic policy flies one episode on num_envs drones from this seed's starts
//                            # and dynamics (it must not be an eval seed); checkpoints/best_val.pt keeps the best
//                            # (most successes, then the higher mean return), validation.csv every result
//   env:    {...}            # the navigation environment, sim/nav_env_config.h (task: nav)
//   scenes: [gate_left, gate_mid, gate_right]   # optional: the batch's envs spread over these scenes at once,
//                            # one renderer each (learn/scene_mixture_env.h; env.scene then only names the
//                            # default evaluation scene); validation flies every one of them
//   task: nav                # nav (NavEnv) | hover (learn/hover_env.h, state only)
//   hover:  {...}            # learn/hover_env.h, with task: hover
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/yaml_reader.h"
#include "learn/hover_env.h"
#include "learn/policy_inputs.h"
#include "sim/nav_env_config.h"

namespace gradnav::learn {

struct TrainConfig {
  std::uint64_t seed = 1;
  int num_threads = 2;
  int max_epochs = 200;
  int horizon = 32;
  double gamma = 0.99;
  double lambda = 0.95;
  double lpf = 0.5;
  bool obs_rms = true;
  int save_interval = 50;

  std::vector<int64_t> actor_units{512, 256, 128};
  double actor_lr = 1e-4;
  double log_std_init = -1.0;

  std::vector<int64_t> critic_units{512, 256, 128};
  double critic_lr = 1e-4;
  int critic_iterations = 16;
  int critic_batches = 4;
  double target_alpha = 0.2;

  bool cenet_enabled = true;
  int history = 5;
  int latent = 16;
  std::vector<int64_t> cenet_encoder_units{256, 256, 256};
  std::vector<int64_t> cenet_decoder_units{32, 64, 128, 256};
  double kl_weight = 1.0;
  double cenet_lr = 5e-4;
  double cenet_weight_decay = 1e-2;
  int cenet_iterations = 1;

  std::string backbone = "small_cnn";
  std::string backbone_weights;  // absolute after from_yaml; "" = frozen random
  int embedding = 24;
  bool train_projection = false;
  std::string visual_input = "rgb";  // rgb | depth
  double aux_waypoint = 0.0;         // weight of the auxiliary waypoint loss (0 = off)
  int aux_samples = 8;               // envs per rollout step whose image joins the auxiliary loss
  int aux_iterations = 4;            // AdamW steps per epoch on the epoch's samples
  bool aux_backbone = false;         // the auxiliary loss trains the conv backbone as well (needs aux_waypoint)

  bool obs_velocity = true;

  double beta1 = 0.7, beta2 = 0.95;
  double weight_decay = 5e-3;
  double grad_norm = 1.0;
  std::string lr_schedule = "cosine";
  double lr_min = 1e-5;

  int eval_num_envs = 10;
  std::vector<std::uint64_t> eval_seeds = {1000, 2000, 3000};

  int validation_interval = 0;  // 0 = no validation
  int validation_num_envs = 10;
  std::uint64_t validation_seed = 77;

  std::string task = "nav";
  sim::NavEnvConfig env;
  std::vector<std::string> scenes;  // non-empty: a mixture of these scenes in one batch (learn/scene_mixture_env.h)
  HoverEnvConfig hover;

  // The learning rate at the start of `epoch` for base rate lr0, over a schedule of `length` epochs
  // (0 = max_epochs).
  double lr_at(double lr0, int epoch, int length = 0) const;
  // What the actor and CENet see of an observation (the ablation switches above).
  PolicyInputs policy_inputs() const;

  static TrainConfig from_yaml(const yaml::Reader& root);
  // YAML text as a Reader (an empty text is an empty map); a syntax error names `file`. Configs stored in
  // checkpoints and given inline are read with it.
  static yaml::Reader reader_of_text(const std::string& text, const std::string& file);
  static TrainConfig load(const std::string& path);
  // From YAML text (a config stored in a checkpoint); `file` names it in errors and anchors relative paths.
  static TrainConfig parse(const std::string& text, const std::string& file);
};

}  // namespace gradnav::learn
