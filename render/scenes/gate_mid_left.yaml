# Recipe of a named scene (render/scene_catalog.h; built by render/scene_synth.cpp). World frame W, metres.
# An extra training placement of the curriculum (experiment curriculum): the gate at y = +0.15 m, between the
# middle gate and gate_heldout, with a distractor layout of its own. Every held-out placement is >= 0.3 m from each
# training one.
course: gate
layout_seed: 15
start: [0, 0, 1.35]
gate: [5.9, 0.15, 1.45]
waypoints: [[4.0, 0.15, 1.35], [5.9, 0.15, 1.45]]
goal: [8.0, 0.15, 1.3]
