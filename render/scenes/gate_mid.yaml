# Recipe of a named scene (render/scene_catalog.h; built by render/scene_synth.cpp). World frame W, metres.
# The paper's middle gate scene: the gate at y ~ 0 m, distractors around it.
course: gate
layout_seed: 12
start: [0, 0, 1.35]
gate: [5.8, -0.1, 1.45]
waypoints: [[4.0, 0.0, 1.35], [5.8, -0.1, 1.45]]
goal: [8.0, 0.0, 1.3]
