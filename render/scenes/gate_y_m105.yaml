# Recipe of a named scene (render/scene_catalog.h; built by render/scene_synth.cpp). World frame W, metres.
# A training placement of the curriculum (experiment curriculum, experiments/configs/curriculum.yaml): the gate at
# y = -1.05 m, with a distractor layout of its own. One of ten placements that fill the gaps between the paper's
# three gates; every held-out gate (gate_heldout, gate_between, gate_outside) is >= 0.2 m from each of them.
course: gate
layout_seed: 23
start: [0, 0, 1.35]
gate: [6, -1.05, 1.45]
waypoints: [[4.0, -1.0, 1.35], [6, -1.05, 1.45]]
goal: [8.0, -1.05, 1.3]
