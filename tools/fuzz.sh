#!/usr/bin/env bash
# The libFuzzer targets of tests/fuzz (issue 18, item 8): builds them with
# clang + ASan + UBSan in build-fuzz/, then runs each for FUZZ_SECONDS
# (default 60) from the committed corpus tests/fuzz/corpus/. New inputs go to
# build-fuzz/corpus-*/ (not committed); a crash leaves its input as
# build-fuzz/crash-* and fails the script. Opt-in CI step: DEHP_CI_FUZZ=1 .ci/run.
#
#   tools/fuzz.sh [--seeds]   --seeds: regenerate tests/fuzz/corpus/ first
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${FUZZ_SECONDS:-60}
command -v clang++ > /dev/null || { echo "fuzz.sh: clang++ missing; run tools/setup.sh --fuzz" >&2; exit 2; }
CC=clang CXX=clang++ cmake -S . -B build-fuzz -DDEHP_FUZZ=ON -DDEHP_BUILD_TESTS=OFF \
    -DDEHP_BUILD_BENCHMARKS=OFF -DDEHP_USE_OPENBLAS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo > /dev/null
cmake --build build-fuzz -j2 --target fuzz_transitions fuzz_files fuzz_make_seeds
if [[ ${1:-} == --seeds ]]; then
  rm -rf tests/fuzz/corpus
  build-fuzz/tests/fuzz/fuzz_make_seeds tests/fuzz/corpus
fi
status=0
for t in transitions files; do
  work=build-fuzz/corpus-$t
  mkdir -p "$work"
  echo "fuzz_$t: ${secs} s from tests/fuzz/corpus/$t"
  (cd build-fuzz && ASAN_OPTIONS=detect_leaks=0 "./tests/fuzz/fuzz_$t" -max_total_time="$secs" \
      -max_len=65536 -rss_limit_mb=2048 -print_final_stats=1 "corpus-$t" \
      "../tests/fuzz/corpus/$t" > "fuzz_$t.log" 2>&1) || status=1
  grep -E "^(stat::number_of_executed_units|stat::peak_rss_mb|#[0-9]+ +DONE)" "build-fuzz/fuzz_$t.log" || true
  if [[ $status -ne 0 ]]; then
    echo "fuzz_$t found a failure:"; tail -n 40 "build-fuzz/fuzz_$t.log"
    break
  fi
done
exit $status
