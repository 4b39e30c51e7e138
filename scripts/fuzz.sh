#!/usr/bin/env bash
# Builds the libFuzzer harnesses of tests/fuzz/ with clang into BUILD (default
# build-fuzz/), writes their seed corpora, and runs each harness in turn for
# FUZZ_SECONDS (default 60). Prints one line per harness (executions, coverage
# and features from libFuzzer's final line, findings) and exits non-zero when
# any harness found something.
#
#   scripts/fuzz.sh [BUILD]
#   FUZZ_SECONDS=300 FUZZERS="hairply capture" scripts/fuzz.sh
#
# BUILD/fuzz/corpus/<harness>/ keeps what each run found interesting (the next
# run starts from it); BUILD/fuzz/findings/<harness>/ holds crashing inputs
# (replay one with `BUILD/fuzz/fuzz_<harness> FILE`; a fixed one goes into the
# reader's bad-input test, core/*_test.cc or sim/*_test.cc).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build-fuzz}
FUZZ_SECONDS=${FUZZ_SECONDS:-60}
FUZZERS=${FUZZERS:-hairhair hairdata hairply hairbin hairtfx meshobj meshply capture scene study options}
JOBS=${JOBS:-$(nproc)}

for tool in clang clang++; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "fuzz: $tool is missing; run HAIRLAB_SETUP_FUZZ=1 bash scripts/setup.sh" >&2
    exit 1
  fi
done
generator=()
command -v ninja >/dev/null 2>&1 && generator=(-G Ninja)
# -O1 with line tables (what libFuzzer's documentation suggests) and without
# NDEBUG, so that Eigen's and the code's own asserts fire too.
CC=clang CXX=clang++ cmake -S . -B "$BUILD" "${generator[@]}" -DCMAKE_BUILD_TYPE=Fuzz \
  -DCMAKE_CXX_FLAGS_FUZZ="-O1 -gline-tables-only" -DCMAKE_C_FLAGS_FUZZ="-O1 -gline-tables-only" \
  -DHAIRLAB_FUZZ=ON -DHAIRLAB_BUILD_TESTS=OFF -DHAIRLAB_BUILD_BENCH=OFF >/dev/null
cmake --build "$BUILD" -j "$JOBS" --target fuzzers

out="$BUILD/fuzz"
rm -rf "$out/seeds"
"$out/fuzz_make_seeds" . "$out/seeds"

summary=()
failed=0
for f in $FUZZERS; do
  exe="$out/fuzz_$f"
  if [ ! -x "$exe" ]; then
    echo "fuzz: no harness $f (have: $(cd "$out" && ls fuzz_* | sed 's/^fuzz_//' | grep -v make_seeds | tr '\n' ' '))" >&2
    exit 1
  fi
  mkdir -p "$out/corpus/$f" "$out/findings/$f" "$out/seeds/$f"
  log="$out/$f.log"
  echo "== fuzz_$f for ${FUZZ_SECONDS} s (log: $log)"
  rc=0
  # -timeout: one input taking 10 s is a finding (a reader must fail fast);
  # -rss_limit_mb: so must one that needs 2 GB.
  "$exe" -max_total_time="$FUZZ_SECONDS" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$out/findings/$f/" "$out/corpus/$f" "$out/seeds/$f" >"$log" 2>&1 || rc=$?
  final=$(grep -E '^#[0-9]+' "$log" | tail -1 || true)
  execs=$(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}' || true)
  cov=$(echo "$final" | grep -oE 'cov: [0-9]+' | awk '{print $2}' || true)
  ft=$(echo "$final" | grep -oE 'ft: [0-9]+' | awk '{print $2}' || true)
  found=$(find "$out/findings/$f" -type f -newer "$out/seeds" | wc -l)
  if [ "$rc" -ne 0 ]; then
    failed=1
    grep -E 'ERROR: |SUMMARY: |runtime error|uncaught exception|what\(\)' "$log" | head -5 || true
  fi
  summary+=("$(printf '%-10s execs %-10s cov %-6s ft %-7s findings %s' "$f" "${execs:-?}" "${cov:-?}" "${ft:-?}" "$found")")
done
echo "== fuzz summary (${FUZZ_SECONDS} s each)"
printf '%s\n' "${summary[@]}"
exit $failed
