#!/usr/bin/env bash
# Runs every libFuzzer target of tests/fuzz for a bounded time on its committed seed corpus.
# Usage: scripts/fuzz.sh BUILD_DIR [SECONDS_PER_TARGET]   (BUILD_DIR configured with
# -DDRIVEPOP_FUZZ=ON and clang++-14; scripts/test.sh's asan stage). New inputs go to a scratch
# corpus, not into the committed one; a crash leaves crash-* in the scratch folder and fails.
# Every crash found becomes a regression input under tests/fuzz/regressions/<target>/, which
# this script also replays.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:?build dir}
seconds=${2:-60}
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
for t in config driver_csv subjects_csv model_file; do
  bin="$build/tests/fuzz/fuzz_$t"
  cmake --build "$build" --target "fuzz_$t" >/dev/null
  mkdir -p "$scratch/$t"
  if [ -d "tests/fuzz/regressions/$t" ] && [ -n "$(ls -A "tests/fuzz/regressions/$t")" ]; then
    "$bin" -runs=0 "tests/fuzz/regressions/$t"/*  # replay: must not crash
  fi
  echo "fuzz_$t: $seconds s"
  # A fixed seed (DRIVEPOP_FUZZ_SEED, default 1) keeps CI's run repeatable; set another to explore.
  ASAN_OPTIONS=detect_leaks=0 "$bin" -seed="${DRIVEPOP_FUZZ_SEED:-1}" -max_total_time="$seconds" \
    -max_len=8192 -timeout=10 \
    -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$scratch/$t/" \
    "$scratch/$t" "tests/fuzz/corpus/$t"
done
