# Recipe of a named scene (render/scene_catalog.h; built by render/scene_synth.cpp). World frame W, metres.
# The paper's long course through the middle gate: the gate, then unstructured obstacles past three more waypoints.
course: long
layout_seed: 21
start: [0, 0, 1.25]
gate: [5.8, -0.1, 1.6]
waypoints: [[5.8, -0.1, 1.6], [7.6, 0.7, 1.3], [9.7, 1.5, 0.9], [11.8, 0.0, 1.5]]
goal: [11.8, 0.0, 1.5]
# The reference planner's destination (reference §6): the layout keeps it clear too.
keep_clear: [[13.0, -2.0, 1.4]]
