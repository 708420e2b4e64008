# gradnav experiment curriculum, depth: experiments/configs/default.yaml with
#   {env: {episode_length: 400}}
#   {max_epochs: 180, env: {scene: gate_left}}
#   {visual: {input: depth}, env: {render: {rgb: false}}}
seed: 1
num_threads: 1
max_epochs: 180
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
visual: {backbone: small_cnn, weights: "", embedding: 24, input: depth}
optim: {betas: [0.7, 0.95], weight_decay: 5.0e-3, grad_norm: 1.0, lr_schedule: cosine, lr_min: 1.0e-5}
eval: {num_envs: 10, seed: 1000}
task: nav
env:
  scene: gate_left
  num_envs: 32
  episode_length: 400
  seed: 1
  num_threads: 2
  render: {rgb: false}
