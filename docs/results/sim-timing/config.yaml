budget: small
scene: long_traj_mid
num_envs: 128
threads: 0
steps: 64
horizon: 32
horizons: 2
spread: true
