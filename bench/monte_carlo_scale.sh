#!/usr/bin/env bash
# Wall time and peak memory of a large Monte Carlo in one process (docs/monte-carlo.md,
# "At scale"): hoverlab design on the F450, then N runs (default 100000) of recovery-45deg
# with the three controllers, timed by /usr/bin/time (wall, user CPU, peak RSS).
#   bench/monte_carlo_scale.sh BUILD_DIR [N] [THREADS]
set -euo pipefail
build=${1:-build}
runs=${2:-100000}
threads=${3:-2}
work=$(mktemp -d /tmp/hoverlab_mc_scale_XXXXXX)
trap 'rm -rf "$work"' EXIT
"$build/cli/hoverlab" design airframes/dji-f450.toml -o "$work/gains.json" > /dev/null
/usr/bin/time -f "runs $runs, threads $threads: %e s wall, %U s user, %M KB peak RSS" \
  "$build/cli/hoverlab" validate airframes/dji-f450.toml --gains "$work/gains.json" --scenario recovery-45deg \
  --monte-carlo "$runs" --seed 1 --threads "$threads" --quiet --report "$work/report" | head -1
grep -E '^\| (pd|pid|lqr) \|' "$work/report/report.md"
