#!/usr/bin/env bash
# Runs every libFuzzer target of build-asan/ (tools/setup.sh --sanitize) for a bounded time.
# Usage: tools/run_fuzzers.sh [SECONDS_EACH (default 60) | ci] [TARGET ...]
# `ci`: a fixed mutation seed and a fixed number of inputs per target (15-40 s each
# here, at most 120 s), so CI replays exactly the fuzzing that passed before a push; a
# time budget explores further but differently each time.
# Each target starts from its seed corpus and its saved findings (tests/fuzz/). A finding
# (a crash, a sanitizer report, a message that does not name the file, an input slower
# than 60 s or over 2 GiB) is copied to tests/fuzz/regressions/<target>/, where the
# ordinary test suite replays it from then on, and the script exits 1.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
shift || true
declare -A ci_runs=([scenario]=10000 [image_set_spec]=10000 [labels]=15000 [calibration]=60000 [telemetry]=80000 [bag]=4000
  [sweep]=2000 [rosbag2_folder]=60000 [db3]=40000 [jpeg_markers]=2000000 [set_override]=15000
  [ros1_bag]=20000)
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=(scenario image_set_spec labels calibration telemetry bag sweep rosbag2_folder db3 jpeg_markers set_override ros1_bag)
fi

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# One target, its report in $work/$t/report; returns 1 on a finding.
fuzz_one() {
  local t="$1" exe="build-asan/tests/fuzz/fuzz_$1" p f
  local inputs=() existing=() seeds=() budget=()
  IFS=';' read -r -a inputs < "build-asan/tests/fuzz/fuzz_$t.inputs"
  for p in "${inputs[@]}"; do [ -e "$p" ] && existing+=("$p"); done
  mkdir -p "$work/$t/corpus" "$work/$t/findings"
  exec > "$work/$t/report" 2>&1
  echo "== fuzz_$t for ${seconds}$([ "$seconds" = ci ] && echo " (seed 1, ${ci_runs[$t]} inputs)" || echo " s") (seeds: ${existing[*]})"
  # Inputs from a folder or files go in as seeds; libFuzzer reads files given in a
  # folder only, so single files are copied into the working corpus.
  for p in "${existing[@]}"; do
    if [ -d "$p" ]; then seeds+=("$p"); else cp "$p" "$work/$t/corpus/"; fi
  done
  budget=(-max_total_time="$seconds")
  if [ "$seconds" = ci ]; then budget=(-seed=1 -runs="${ci_runs[$t]}" -max_total_time=120); fi
  if ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
      "$exe" "${budget[@]}" -timeout=60 -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 \
      -artifact_prefix="$work/$t/findings/" "$work/$t/corpus" "${seeds[@]}" > "$work/$t/log" 2>&1; then
    grep -E "^(#[0-9]+.*DONE|stat::number_of_executed_units|stat::new_units_added)" "$work/$t/log" || true
    return 0
  fi
  tail -40 "$work/$t/log"
  mkdir -p "tests/fuzz/regressions/$t"
  for f in "$work/$t/findings"/*; do
    [ -e "$f" ] || continue
    cp "$f" "tests/fuzz/regressions/$t/"
    echo "run_fuzzers: finding saved as tests/fuzz/regressions/$t/$(basename "$f") (replayed by ctest from now on)"
  done
  return 1
}

for t in "${targets[@]}"; do
  exe="build-asan/tests/fuzz/fuzz_$t"
  if [ ! -x "$exe" ]; then echo "run_fuzzers: $exe missing: build it with tools/setup.sh --sanitize" >&2; exit 2; fi
done
# As many targets at once as there are cores (each libFuzzer process is single-threaded,
# and its seed and input count make its run the same whatever runs beside it); the
# reports are printed in the targets' order.
parallel=$(nproc)
for t in "${targets[@]}"; do
  while [ "$(jobs -rp | wc -l)" -ge "$parallel" ]; do wait -n || true; done
  (fuzz_one "$t" && rc=0 || rc=$?; echo "$rc" > "$work/$t.rc") &
done
wait
status=0
for t in "${targets[@]}"; do
  cat "$work/$t/report"
  [ "$(cat "$work/$t.rc" 2>/dev/null)" = 0 ] || status=1
done
exit $status
