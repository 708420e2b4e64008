task: hover
seed: 1
num_threads: 1
gamma: 0.99
lambda: 0.95
lpf: 0.5
obs_rms: true
actor: {units: [512, 256, 128], lr: 1.0e-3, log_std_init: -1.0}
critic: {units: [512, 256, 128], lr: 1.0e-3, iterations: 8, num_batch: 4, target_alpha: 0.2}
cenet: {enabled: true, history: 5, latent: 16, encoder_units: [256, 256, 256], decoder_units: [32, 64, 128, 256],
        kl_weight: 1.0, lr: 5.0e-4, weight_decay: 1.0e-2, iterations: 1}
optim: {betas: [0.7, 0.95], weight_decay: 5.0e-3, grad_norm: 1.0, lr_schedule: cosine, lr_min: 1.0e-5}
eval: {num_envs: 32, seed: 1000}
hover: {num_envs: 32, episode_length: 100, seed: 1}
horizon: 32
ppo: {clip: 0.1, entropy_coef: 1.0e-3, value_coef: 0.5, epochs: 5, minibatches: 4}

# experiment: max_epochs: 196
