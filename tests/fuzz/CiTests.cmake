# The CI's robustness tests in the main build (scripts/ci_robustness.sh):
# robustness.build (a fixture: one instrumented build in
# <build>/robustness), robustness.sanitized (a named subset of the suite
# under ASan + UBSan: every reader and every method) and robustness.fuzz.<h>
# (each libFuzzer harness for SLITVIEW_CI_FUZZ_SECONDS, skipped with the
# reason where clang's libFuzzer is missing). Off: -DSLITVIEW_CI_ROBUSTNESS=OFF.
set(SLITVIEW_CI_FUZZ_SECONDS 20 CACHE STRING "seconds each fuzz harness runs in the robustness tests")
set(_rob_dir ${CMAKE_BINARY_DIR}/robustness)
set(_rob_script ${CMAKE_SOURCE_DIR}/scripts/ci_robustness.sh)
add_test(NAME robustness.build COMMAND bash ${_rob_script} build ${_rob_dir})
set_tests_properties(robustness.build PROPERTIES FIXTURES_SETUP slitview_robustness TIMEOUT 3600
  RESOURCE_LOCK slitview_robustness_cpu)
add_test(NAME robustness.sanitized COMMAND bash ${_rob_script} sanitized ${_rob_dir})
set_tests_properties(robustness.sanitized PROPERTIES FIXTURES_REQUIRED slitview_robustness TIMEOUT 1800
  ENVIRONMENT "SLITVIEW_DATA_DIR=${SLITVIEW_DATA_DIR}")
foreach(h dicom nifti nrrd metaimage raw transfer_function display scene mesh quilt_name frames)
  add_test(NAME robustness.fuzz.${h} COMMAND bash ${_rob_script} fuzz ${_rob_dir} ${h} ${SLITVIEW_CI_FUZZ_SECONDS})
  set_tests_properties(robustness.fuzz.${h} PROPERTIES FIXTURES_REQUIRED slitview_robustness SKIP_RETURN_CODE 77
    TIMEOUT 600 RESOURCE_LOCK slitview_robustness_fuzz ENVIRONMENT "SLITVIEW_DATA_DIR=${SLITVIEW_DATA_DIR}")
endforeach()
