# gradnav experiment curriculum, no_cenet: experiments/configs/curriculum.yaml with
#   {cenet: {enabled: false}}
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
  enabled: false
  history: 5
  latent: 16
  encoder_units: [256, 256, 256]
  decoder_units: [32, 64, 128, 256]
  kl_weight: 1.0
  lr: 5.0e-4
  weight_decay: 1.0e-2
  iterations: 1
visual: {backbone: small_cnn, weights: "", embedding: 24, aux_waypoint: 1.0, aux_backbone: true}
optim: {betas: [0.7, 0.95], weight_decay: 5.0e-3, grad_norm: 1.0, lr_schedule: cosine, lr_min: 1.0e-5}
eval: {num_envs: 10, seeds: [1000, 2000, 3000]}
validation: {interval: 25, num_envs: 4, seed: 77}
task: nav
scenes: [gate_left, gate_mid, gate_right, gate_y_m105, gate_y_m095, gate_y_m085, gate_y_m045, gate_y_m035, gate_y_p015, gate_y_p030, gate_y_p070, gate_y_p085, gate_y_p135]
env:
  scene: gate_mid
  num_envs: 33
  episode_length: 400
  seed: 1
  num_threads: 2
  reference: {position_gain: 2.0}
  rewards: {waypoint: 6.0, waypoint_advance: reached, target_height: reference}
