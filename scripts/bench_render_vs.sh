#!/usr/bin/env bash
# Speed-up of this checkout's renderer against an older commit's, measured in one run on one machine:
#   scripts/bench_render_vs.sh BASE_COMMIT [--rounds 3] [bench_render options...]
# Builds BASE_COMMIT's bench_render into a temporary folder (only the render library and the benchmark), builds
# this checkout's, runs the two alternately (base, new, base, new, ...) with the same options and prints, for
# every case of bench_render's tables, the median wall-clock ms of each over the rounds and the ratio base/new.
# The raw outputs stay in ${GRADNAV_BENCH_DIR:-results/bench_render_vs}/.
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 1 ] || { echo "usage: scripts/bench_render_vs.sh BASE_COMMIT [--rounds N] [bench_render options...]" >&2; exit 2; }
BASE=$1
shift
ROUNDS=3
if [ "${1:-}" = "--rounds" ]; then ROUNDS=$2; shift 2; fi
base_sha=$(git rev-parse --verify --quiet "$BASE^{commit}") || { echo "bench_render_vs: unknown commit '$BASE'" >&2; exit 2; }
OUT=${GRADNAV_BENCH_DIR:-results/bench_render_vs}
mkdir -p "$OUT"
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=1

echo "[bench_render_vs] building base ${base_sha:0:7} in $TMP"
git archive "$base_sha" | tar -x -C "$TMP"
mkdir -p "$TMP/src" && (cd "$TMP" && find . -maxdepth 1 ! -name . ! -name src -exec mv {} src/ \;)
cmake -S "$TMP/src" -B "$TMP/build" -G Ninja -DCMAKE_BUILD_TYPE=Release ${GRADNAV_CMAKE_ARGS:-} >/dev/null
ninja -C "$TMP/build" -j "${GRADNAV_JOBS:-2}" bench_render >/dev/null
echo "[bench_render_vs] building this checkout ($(git rev-parse --short HEAD)$(git diff --quiet HEAD -- render experiments || echo ', with uncommitted changes'))"
cmake -S . -B "${GRADNAV_BUILD_DIR:-build}" -G Ninja -DCMAKE_BUILD_TYPE=Release ${GRADNAV_CMAKE_ARGS:-} >/dev/null
ninja -C "${GRADNAV_BUILD_DIR:-build}" -j "${GRADNAV_JOBS:-2}" bench_render >/dev/null

# Both read the same scene files (the default scene is synthesized once, by whichever runs first).
for r in $(seq 1 "$ROUNDS"); do
  echo "[bench_render_vs] round $r/$ROUNDS: base"
  "$TMP/build/experiments/bench_render" "$@" >"$OUT/base_$r.md"
  echo "[bench_render_vs] round $r/$ROUNDS: new"
  "${GRADNAV_BUILD_DIR:-build}/experiments/bench_render" "$@" >"$OUT/new_$r.md"
done

# Table rows look like "| case | ms | frames/s | CPU ms |"; the case is the first cell, the wall ms the second.
echo
echo "## bench_render: this checkout ($(git rev-parse --short HEAD)) against ${base_sha:0:7}, $ROUNDS alternated rounds, $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"
echo
echo "| case | ${base_sha:0:7} ms per batch | this ms per batch | speed-up |"
echo "|---|---:|---:|---:|"
awk -F'|' '
  function median(s,   n, a, i, j, t) { n = split(s, a, " "); for (i = 1; i <= n; i++) for (j = i + 1; j <= n; j++) if (a[j] + 0 < a[i] + 0) { t = a[i]; a[i] = a[j]; a[j] = t }
                                        return n % 2 ? a[(n + 1) / 2] : (a[n / 2] + a[n / 2 + 1]) / 2 }
  FNR == 1 { who = (FILENAME ~ /base_/) ? "b" : "n"; sec = 0 }
  /^## / { sec++ }
  /^\| *[0-9]/ { c = $2; gsub(/ /, "", c); key = sec ":" c; if (!(key in seen)) { seen[key] = 1; order[++k] = key; label[key] = c }
                 ms[who, key] = ms[who, key] " " $3 }
  END { for (i = 1; i <= k; i++) { key = order[i]; b = median(ms["b", key]); n = median(ms["n", key])
          printf "| %s%s | %.1f | %.1f | **%.2fx** |\n", label[key], (key ~ /^2:/ ? " Gaussians, 64x36" : ""), b, n, b / n } }
' "$OUT"/base_*.md "$OUT"/new_*.md | tee "$OUT/speedup.md"
