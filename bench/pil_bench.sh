#!/usr/bin/env bash
# Wall time of one 5 s scenario (recovery-45deg, the three controllers of the F450's design)
# under processor in the loop (docs/firmware.md, "Processor in the loop"), the image build
# included, against the same validation in software in the loop; median of REPEATS (default 3)
# runs each, timed by /usr/bin/time in this one run:
#   bench/pil_bench.sh BUILD_DIR [REPEATS]
# Prints one line per configuration: the median and every run's wall time, and the PIL run's
# instruction counts (metrics.json "pil").
set -euo pipefail
build=${1:-build}
repeats=${2:-3}
work=$(mktemp -d /tmp/hoverlab_pil_bench_XXXXXX)
trap 'rm -rf "$work"' EXIT
"$build/cli/hoverlab" design airframes/dji-f450.toml -o "$work/gains.json" > /dev/null
median() { sort -g | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }'; }
for config in "sil float" "m4f float" "m0 q15" "m0 q31"; do
  set -- $config
  target=$1 numeric=$2
  pil=()
  [ "$target" != sil ] && pil=(--pil "$target")
  times=()
  for _ in $(seq "$repeats"); do
    rm -rf "$work/report"
    t=$( { /usr/bin/time -f "%e" "$build/cli/hoverlab" validate airframes/dji-f450.toml --gains "$work/gains.json" \
           --scenario recovery-45deg --numeric "$numeric" "${pil[@]}" --quiet --report "$work/report" > /dev/null; } 2>&1 )
    times+=("$t")
  done
  m=$(printf '%s\n' "${times[@]}" | median)
  echo "$target $numeric: median ${m} s wall (runs: ${times[*]} s)"
  if [ "$target" != sil ]; then
    /usr/bin/python3 - "$work/report/metrics.json" <<'PY'
import json, sys
p = json.load(open(sys.argv[1]))["pil"]
print("  flash %d B, RAM %d B; budget %.0f cycles (%.0f MHz, %.0f Hz)" % (
    p["flash_bytes"], p["ram_bytes"], p["budget_cycles"], p["clock_hz"] / 1e6, p["loop_rate_hz"]))
for r in p["runs"]:
    print("  %-4s median %5d, max %5d instructions at step %d (%.3f s)" % (
        r["controller"], r["median_instructions"], r["max_instructions"], r["max_step"], r["max_time_s"]))
PY
  fi
done
