# gradnav experiment algorithms, shac_seed1: experiments/configs/default.yaml with
#   {max_epochs: 600}
#   {env: {scene: 'long_traj_mid'}}
#   {seed: 1, env: {seed: 1}}
seed: 1
num_threads: 1
max_epochs: 600
horizon: 32
gamma: 0.99
lambda: 0.95
lpf: 0.5
obs_rms: true
save_interval: 50
actor: {units: [512, 256, 128], lr: 1.0e-3, log_std_init: -1.0}
critic: {units: [512, 256, 128], lr: 1.0e-3, iterations: 8, num_batch: 4, target_alpha: 0.2}
cenet:
  enabled: true
  history: 5
  latent: 16
  encoder_units: [256, 256, 256]
  decoder_units: [32, 64, 128, 256]
  kl_weight: 1.0
  lr: 5.0e-4
  weight_decay: 1.0e-2
  iterations: 1
visual: {backbone: small_cnn, weights: "", embedding: 24}
optim: {betas: [0.7, 0.95], weight_decay: 5.0e-3, grad_norm: 1.0, lr_schedule: cosine, lr_min: 1.0e-5}
eval: {num_envs: 10, seeds: [1000, 2000, 3000]}
validation: {interval: 25, num_envs: 10, seed: 77}
task: nav
env:
  scene: long_traj_mid
  num_envs: 32
  episode_length: 600
  seed: 1
  num_threads: 2
  reference: {position_gain: 2.0}
  rewards: {waypoint: 6.0, waypoint_advance: reached, target_height: reference}
