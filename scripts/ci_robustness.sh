#!/usr/bin/env bash
# The CI's robustness checks, run as ctest tests of the main build
# (tests/fuzz/CiTests.cmake): one instrumented build in BUILD (clang with
# ASan + UBSan and libFuzzer's coverage, -DSLITVIEW_FUZZ=ON; gcc with ASan +
# UBSan where clang or libFuzzer is missing), a sanitized run of a named
# subset of the suite that covers every reader and every rendering method,
# and each fuzz harness for a few seconds.
#   scripts/ci_robustness.sh build BUILD
#   scripts/ci_robustness.sh sanitized BUILD
#   scripts/ci_robustness.sh suite BUILD      the whole suite under the sanitizers
#   scripts/ci_robustness.sh fuzz BUILD HARNESS SECONDS
# Exit 77 (ctest: skipped) with the reason when the tools are missing.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
what="${1:?build, sanitized or fuzz}"
build="${2:?build folder}"
jobs="${SLITVIEW_CI_JOBS:-2}"

# The subset: every reader (NIfTI, NRRD, MetaImage, raw, DICOM; bad input,
# fuzz regression inputs), images, transfer functions, quilts, the frame
# loader, and phantom tests of each method (reference, cpu, raycast,
# slices2d, slices3d, splat) with clip and crop.
targets=(test_renderer_io_readers test_renderer_io_dicom test_renderer_io_badinput test_renderer_io_robustness
         test_renderer_image_io test_renderer_transfer_function test_renderer_reference test_renderer_cpu
         test_gl_raycast test_gl_slices2d test_gl_slices3d test_gl_splat test_multiview_quilt test_simulator_inputs)
subset='^renderer\.(Io[A-Za-z]*|ImageIo|TransferFunction)\.'
subset+='|^renderer\.Reference\.(HomogeneousSlabStraightOnAndOblique|MipOfThePhantomIsTheMaximumAlongTheRay|IsosurfaceOfALinearFieldIsAPlane|PiecewiseLinearColumnWithJumpsHasItsClosedForm|FixedStepEarlyTerminationStopsAtTheThreshold)$'
subset+='|^renderer\.Cpu\.(ModesOnPhantomMatchReference|ClipPlaneAndCropBoxMatchReference|PlanEqualsViewsComposedColumnByColumn|RowSharingOnAndOffAgree)$'
subset+='|^gl\.Raycast\.(ModesOnPhantomMatchReference|ClipPlanesAndCropBoxMatchReference)$|^gl\.RaycastPlan\.ShutterFramesEqualComposedSingleViewRenders$'
subset+='|^gl\.Slices2d\.(EveryModeOnThePhantom|ClipPlaneAndCropBoxMatchReference)$'
subset+='|^gl\.Slices3d\.(PhantomModesMatchReference|ClipPlanesAndCropBoxMatchReference)$'
subset+='|^gl\.Splat\.(HomogeneousCubeGivesTheClosedForm|IntensityModesMatchReference|IsosurfaceMatchesReference)$'
subset+='|^multiview\.Quilt\.|^simulator\.Inputs\.'

have_libfuzzer() {
  command -v clang++ >/dev/null || return 1
  local d
  d="$(mktemp -d)"
  printf 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }\n' >"$d/f.cpp"
  clang++ -fsanitize=fuzzer,address,undefined "$d/f.cpp" -o "$d/f" >/dev/null 2>&1
  local rc=$?
  rm -rf "$d"
  return $rc
}

case "$what" in
  build)
    start=$(date +%s)
    # The build lists each test program's tests (gtest discovery) under ASan:
    # leak reports at the exit of a listing are not the suite's.
    export ASAN_OPTIONS="detect_leaks=0"
    # ccache hits across clones and build folders (paths under the source
    # tree are hashed relative to it).
    export CCACHE_BASEDIR="$root" CCACHE_NOHASHDIR=1
    if have_libfuzzer; then
      echo "robustness: clang with libFuzzer, ASan and UBSan in $build"
      # -O1 with line tables only: about half the compile time of
      # RelWithDebInfo, stack traces with file and line.
      CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=CI -DCMAKE_CXX_FLAGS_CI="-O1 -gline-tables-only" \
        -DCMAKE_C_FLAGS_CI="-O1 -gline-tables-only" -DSLITVIEW_FUZZ=ON \
        -DSLITVIEW_WITH_BENCHMARKS=OFF -DSLITVIEW_CI_ROBUSTNESS=OFF >/dev/null
      cmake --build "$build" -j"$jobs" --target slitview_fuzzers "${targets[@]}"
      touch "$build/.fuzzers"
    else
      echo "robustness: clang++ or libFuzzer missing (Debian: clang): gcc with ASan and UBSan in $build, no fuzzers"
      cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=CI -DCMAKE_CXX_FLAGS_CI="-O1 -g1" -DCMAKE_C_FLAGS_CI="-O1 -g1" \
        -DSLITVIEW_SANITIZE=ON \
        -DSLITVIEW_WITH_BENCHMARKS=OFF -DSLITVIEW_CI_ROBUSTNESS=OFF >/dev/null
      cmake --build "$build" -j"$jobs" --target "${targets[@]}"
      rm -f "$build/.fuzzers"
    fi
    echo "robustness: build $(( $(date +%s) - start )) s"
    ;;
  sanitized)
    export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:detect_stack_use_after_return=0"
    export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
    export LSAN_OPTIONS="suppressions=$root/scripts/sanitize.supp:print_suppressions=0"
    ctest --test-dir "$build" --output-on-failure -j"$jobs" --timeout 600 -R "$subset"
    ;;
  suite)
    # The whole test suite under ASan + UBSan in BUILD (after `build`, which
    # builds only the subset's programs, every target is built here).
    export ASAN_OPTIONS="detect_leaks=0"
    cmake --build "$build" -j"$jobs"
    export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:detect_stack_use_after_return=0"
    export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
    export LSAN_OPTIONS="suppressions=$root/scripts/sanitize.supp:print_suppressions=0"
    ctest --test-dir "$build" --output-on-failure -j"$jobs" --timeout 900
    ;;
  fuzz)
    harness="${3:?harness}"
    seconds="${4:-20}"
    if [ ! -e "$build/.fuzzers" ]; then
      echo "robustness: skipped: clang++ with libFuzzer is missing (Debian: apt-get install clang), no fuzz harnesses built"
      exit 77
    fi
    # Reproducible in CI: a fixed seed and at most 2000 executions (within
    # the time cap), so that a run repeats inputs checked clean instead of
    # drawing new ones (open campaigns: scripts/fuzz.sh, docs/architecture.md).
    SLITVIEW_FUZZ_SEED="${SLITVIEW_FUZZ_SEED:-1}" SLITVIEW_FUZZ_RUNS="${SLITVIEW_FUZZ_RUNS:-2000}" \
      SLITVIEW_FUZZ_BUILD="$build" SLITVIEW_FUZZ_NO_BUILD=1 bash "$root/scripts/fuzz.sh" "$seconds" "$harness"
    ;;
  *) echo "ci_robustness: unknown step '$what'"; exit 2 ;;
esac
