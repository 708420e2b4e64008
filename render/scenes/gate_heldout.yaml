# Recipe of a named scene (render/scene_catalog.h; built by render/scene_synth.cpp). World frame W, metres.
# Held out of the curriculum (experiment curriculum): a gate position between the trained ones and a distractor
# layout (layout_seed) no training scene has.
course: gate
layout_seed: 18
start: [0, 0, 1.35]
gate: [6.0, 0.5, 1.45]
waypoints: [[4.0, 0.45, 1.35], [6.0, 0.5, 1.45]]
goal: [8.0, 0.5, 1.3]
