# The named scenes (render/scene_catalog.h), in the order `gradnav scene make all` and bench_plan take them.
# Each has its recipe <name>.yaml in this folder.
scenes: [gate_left, gate_mid, gate_right, gate_y_m105, gate_y_m095, gate_y_m085, gate_y_m045, gate_y_m035, gate_y_p015, gate_y_p030, gate_y_p070, gate_y_p085, gate_y_p135, gate_heldout, gate_between, gate_outside, long_traj_mid, long_traj_right]
