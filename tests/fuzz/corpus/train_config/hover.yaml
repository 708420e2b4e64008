task: hover
seed: 3
num_threads: 1
horizon: 16
save_interval: 0
actor: {units: [32, 32], lr: 2e-3}
critic: {units: [32, 32], lr: 2e-3, iterations: 2, num_batch: 2}
cenet: {encoder_units: [32], decoder_units: [32], latent: 4, lr: 1e-3}
optim: {lr_schedule: constant}
hover:
  num_envs: 16
  episode_length: 60
  seed: 5
  target: [1.0, 0.0, 1.5]
  start: [0.0, 0.0, 1.0]
  start_range: 1.0
  survival: 1.0
  distance: -1.0
  velocity: -0.05
  action: -0.05
  max_distance: 4.0
  success_radius: 0.3
  dynamics: {mass: 0.9}
  domain_randomization: false
