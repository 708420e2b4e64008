# Every section, with a relative backbone weights path and a nested env (reference CSV, rewards, termination).
seed: 2
max_epochs: 10
lpf: 1.0
obs_rms: false
cenet: {enabled: false}
visual: {backbone: squeezenet, weights: weights/squeezenet.pt, embedding: 24}
optim: {betas: [0.5, 0.9], lr_schedule: linear, lr_min: 0.0}
eval: {num_envs: 2, seed: 7}
task: nav
env:
  scene: scenes/custom.yaml
  num_envs: 4
  dtype: float64
  render: {enabled: true, rgb: false, width: 64, height: 36}
  reference: {source: csv, csv: ref.csv, speed: 2.0}
  rewards: {survival: 1.0, target_height: 1.2}
  termination: {max_speed: 5.0, collision: false}
  success: {end_on_goal: true}
