#!/usr/bin/env bash
# Determinism check (issue 8): the same seed and thread count give bit-identical outputs, run after run, for scene
# synthesis, the renderer, the planner and training (metrics CSV); it also reports whether the outputs change with the thread count
# (docs/reliability.md says which may). Exits 1 when a same-seed, same-thread-count pair differs, or when a
# different seed does not change the planner's output (the comparison would then prove nothing).
#   scripts/determinism.sh [thread counts, default "1 2"]
# Env: GRADNAV_BUILD_DIR (default build): uses <dir>/experiments/gradnav.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${GRADNAV_BUILD_DIR:-build}/experiments/gradnav
THREADS=(${1:-1 2})
[ -x "$BIN" ] || { echo "[determinism] $BIN not built (ninja -C ${GRADNAV_BUILD_DIR:-build} gradnav)" >&2; exit 2; }
tmp=$(mktemp -d /tmp/gradnav_determinism.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
status=0
h() { sha256sum "$1" | cut -c1-16; }
same() {  # same <what> <file a> <file b>
  if cmp -s "$2" "$3"; then echo "[determinism] $1: identical ($(h "$2"))"
  else echo "[determinism] $1: DIFFERENT ($(h "$2") vs $(h "$3"))"; status=1; fi
}
across() {  # across <what> <file per thread count ...>: informative only
  local ref=$1; shift; local first=$1 all=1
  for f in "$@"; do cmp -s "$first" "$f" || all=0; done
  if [ $all = 1 ]; then echo "[determinism] $ref across threads ${THREADS[*]}: identical"
  else echo "[determinism] $ref across threads ${THREADS[*]}: differs ($(for f in "$@"; do h "$f"; done | tr '\n' ' '))"; fi
}

for run in a b; do
  OMP_NUM_THREADS=${THREADS[0]} "$BIN" scene make gate_mid --gaussians 20000 --seed 3 -o "$tmp/scene_$run" >/dev/null
done
same "scene synthesis (seed 3)" "$tmp/scene_a/gate_mid.ply" "$tmp/scene_b/gate_mid.ply"
# A first waypoint beside the gate, so that the straight leg to it crosses the gate's frame and OMPL must search
# (the named scenes' legs are all straight and free, which would make the planner's seed irrelevant).
scene="$tmp/scene_a/gate_mid_detour.yaml"
sed 's/^  - \[4, 0, 1.35[0-9]*\]$/  - [6.5, 0.6, 1.45]/' "$tmp/scene_a/gate_mid.yaml" > "$scene"
cmp -s "$scene" "$tmp/scene_a/gate_mid.yaml" && { echo "[determinism] could not place the detour waypoint" >&2; exit 2; }

render_outs=(); plan_outs=()
for t in "${THREADS[@]}"; do
  for run in a b; do
    OMP_NUM_THREADS=$t "$BIN" render --scene "$scene" --pose 2 0.2 1.4 1 0 0 0.05 --width 160 --height 90 \
      -o "$tmp/render_t${t}_$run.png" >/dev/null
    OMP_NUM_THREADS=$t "$BIN" plan --scene "$scene" --seed 7 --iterations 400 -o "$tmp/plan_t${t}_$run.csv" >/dev/null
  done
  same "render, $t thread(s)" "$tmp/render_t${t}_a.png" "$tmp/render_t${t}_b.png"
  same "plan seed 7, $t thread(s)" "$tmp/plan_t${t}_a.csv" "$tmp/plan_t${t}_b.csv"
  render_outs+=("$tmp/render_t${t}_a.png"); plan_outs+=("$tmp/plan_t${t}_a.csv")
done
across "render" "${render_outs[@]}"
across "plan seed 7" "${plan_outs[@]}"

# Training (state-only hover task, small networks): the metrics CSV without its wall-clock columns (seconds, fps).
# The trainer sets LibTorch's intra-op threads from the config's num_threads.
if "$BIN" train --help >/dev/null 2>&1; then
  train_outs=()
  for t in "${THREADS[@]}"; do
    cat > "$tmp/hover_t$t.yaml" <<YAML
task: hover
seed: 3
num_threads: $t
horizon: 16
save_interval: 0
actor: {units: [32, 32], lr: 2e-3}
critic: {units: [32, 32], lr: 2e-3, iterations: 2, num_batch: 2}
cenet: {encoder_units: [32], decoder_units: [32], latent: 4, lr: 1e-3}
hover: {num_envs: 64, episode_length: 60, seed: 5}
YAML
    for run in a b; do
      OMP_NUM_THREADS=$t "$BIN" train --config "$tmp/hover_t$t.yaml" --epochs 8 -q -o "$tmp/train_t${t}_$run" >/dev/null
      cut -d, -f1-14,17-19 "$tmp/train_t${t}_$run/metrics.csv" > "$tmp/metrics_t${t}_$run.csv"
    done
    same "train metrics (8 epochs), $t thread(s)" "$tmp/metrics_t${t}_a.csv" "$tmp/metrics_t${t}_b.csv"
    train_outs+=("$tmp/metrics_t${t}_a.csv")
  done
  across "train metrics" "${train_outs[@]}"
else
  echo "[determinism] train: this gradnav has no train command (learn/ not built)"
fi

OMP_NUM_THREADS=${THREADS[0]} "$BIN" plan --scene "$scene" --seed 8 --iterations 400 -o "$tmp/plan_seed8.csv" >/dev/null
if cmp -s "$tmp/plan_seed8.csv" "$tmp/plan_t${THREADS[0]}_a.csv"; then
  echo "[determinism] plan: seeds 7 and 8 give the SAME trajectory: the check cannot see a difference"; status=1
else
  echo "[determinism] plan: seeds 7 and 8 differ, as they should"
fi
exit $status
