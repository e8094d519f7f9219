#!/usr/bin/env bash
# Builds slitview with AddressSanitizer and UndefinedBehaviorSanitizer
# (-DSLITVIEW_SANITIZE=ON, in build-asan) and runs the test suite under them:
# any memory error, leak or undefined behaviour fails the run.
#   scripts/sanitize.sh            the whole suite
#   scripts/sanitize.sh --subset   the readers (every format, bad input,
#                                  robustness), the reference renderer, the
#                                  transfer functions, phantoms, views,
#                                  multiview and simulator cores, and every
#                                  rendering method's own tests (tests/gl)
#   scripts/sanitize.sh REGEX      the CTest tests matching REGEX
#   SLITVIEW_SANITIZE_BUILD  build folder (default build-asan)
#   SLITVIEW_SANITIZE_JOBS   build and test jobs (default nproc)
# The robustness tests (robustness.*: their own sanitized build and the fuzz
# runs) are left out: they are sanitizer runs themselves.
# Leaks inside the system GL stack (Mesa's llvmpipe, LLVM) are not ours and
# are suppressed (scripts/sanitize.supp); everything else is reported.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${SLITVIEW_SANITIZE_BUILD:-$root/build-asan}"
jobs="${SLITVIEW_SANITIZE_JOBS:-$(nproc)}"
regex=""
targets=()
case "${1:-}" in
  "") ;;
  --subset)
    regex='^(renderer\.|multiview\.|simulator\.|gl\.)'
    ;;
  *) regex="$1" ;;
esac

start=$(date +%s)
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSLITVIEW_SANITIZE=ON \
  -DSLITVIEW_WITH_BENCHMARKS=OFF -DSLITVIEW_CI_ROBUSTNESS=OFF >/dev/null
if [ -n "$regex" ] && [ "${1:-}" = "--subset" ]; then
  # Only the test programs of the subset (and the slitview binary they run).
  while IFS= read -r t; do targets+=(--target "$t"); done < <(
    cd "$root/tests" && for f in renderer/*_test.cpp multiview/*_test.cpp simulator/*_test.cpp gl/*_test.cpp; do
      [ -f "$f" ] || continue
      m="${f%%/*}"; n="$(basename "$f" _test.cpp)"; echo "test_${m}_${n}"
    done)
  cmake --build "$build" -j"$jobs" "${targets[@]}"
else
  cmake --build "$build" -j"$jobs"
fi
built=$(date +%s)

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export LSAN_OPTIONS="suppressions=$root/scripts/sanitize.supp:print_suppressions=0"
ctest_args=(--test-dir "$build" --output-on-failure -j"$jobs" --timeout 900)
[ -n "$regex" ] && ctest_args+=(-R "$regex")
set +e
ctest "${ctest_args[@]}"
rc=$?
set -e
end=$(date +%s)
echo "sanitize: build $((built - start)) s, tests $((end - built)) s, exit $rc"
exit $rc
