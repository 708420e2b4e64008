scene: ../scenes/gate_mid.yaml
num_envs: 4
dtype: float64
render: {enabled: false, width: 32, height: 18}
reference: {source: route, speed: 1.5}
dynamics: {mass: 1.2, inertia: [0.01, 0.01, 0.02], thrust_range: [0.1, 0.9]}
domain_randomization: {enabled: true, mass: [1.0, 1.4]}
rewards: {survival: 4.0, target_height: 1.5}
