# Recipe of a named scene (render/scene_catalog.h; built by render/scene_synth.cpp). World frame W, metres.
# The paper's long course through the right gate: the gate, then unstructured obstacles past three more waypoints.
course: long
layout_seed: 22
start: [0, 0, 1.25]
gate: [6.0, -1.2, 1.5]
waypoints: [[6.0, -1.2, 1.5], [7.8, 0.6, 1.1], [9.7, 1.4, 0.7], [11.0, 0.5, 1.3]]
goal: [11.0, 0.5, 1.3]
# The reference planner's destination (reference §6): the layout keeps it clear too.
keep_clear: [[13.0, -2.0, 1.3]]
