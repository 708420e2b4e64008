# The named scenes (render/scene_catalog.h), in the order `gradnav scene make all` and bench_plan take them.
# Each has its recipe <name>.yaml in this folder.
scenes: [gate_left, gate_mid, gate_right, gate_left_inner, gate_mid_left, gate_mid_right, gate_right_inner, gate_heldout, gate_between, gate_outside, long_traj_mid, long_traj_right]
