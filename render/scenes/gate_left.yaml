# Recipe of a named scene (render/scene_catalog.h; built by render/scene_synth.cpp). World frame W, metres.
# The paper's left gate scene: the gate at y ~ +1 m, distractors around it.
course: gate
layout_seed: 11
start: [0, 0, 1.35]
gate: [6.1, 1.1, 1.45]
waypoints: [[4.0, 0.9, 1.35], [6.1, 1.1, 1.45]]
goal: [8.0, 1.0, 1.3]
