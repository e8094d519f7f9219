# libFuzzer harnesses (configure with clang and -DSLITVIEW_FUZZ=ON; scripts/fuzz.sh
# does it in build-fuzz). Every target of the project is instrumented for
# coverage (fuzzer-no-link) and built with ASan and UBSan (UB is fatal), so
# the harnesses see the readers' branches and any memory error or UB stops
# the run. fuzz_make_seeds writes the synthetic part of the seed corpora.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "SLITVIEW_FUZZ needs clang (CC=clang CXX=clang++): libFuzzer is part of clang")
endif()
set(SLITVIEW_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g)
target_compile_options(slitview_warnings INTERFACE ${SLITVIEW_FUZZ_FLAGS})
target_link_options(slitview_warnings INTERFACE -fsanitize=address,undefined)

function(slitview_fuzzer name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE slitview_warnings)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  list(APPEND SLITVIEW_FUZZERS ${name})
  set(SLITVIEW_FUZZERS ${SLITVIEW_FUZZERS} PARENT_SCOPE)
endfunction()

foreach(reader dicom nifti nrrd metaimage raw)
  set(file_dicom input.dcm)
  set(file_nifti input.nii)
  set(file_nrrd input.nrrd)
  set(file_metaimage input.mha)
  set(file_raw input.raw)
  slitview_fuzzer(fuzz_${reader} fuzz_volume.cpp)
  target_link_libraries(fuzz_${reader} PRIVATE slitview_renderer)
  target_compile_definitions(fuzz_${reader} PRIVATE SLITVIEW_FUZZ_READER="${reader}"
                                                    SLITVIEW_FUZZ_FILE="${file_${reader}}")
endforeach()
slitview_fuzzer(fuzz_transfer_function fuzz_transfer_function.cpp)
target_link_libraries(fuzz_transfer_function PRIVATE slitview_renderer)
slitview_fuzzer(fuzz_display fuzz_display.cpp)
target_link_libraries(fuzz_display PRIVATE slitview_multiview)
slitview_fuzzer(fuzz_scene fuzz_scene.cpp)
target_link_libraries(fuzz_scene PRIVATE slitview_renderer)
slitview_fuzzer(fuzz_mesh fuzz_mesh.cpp)
target_link_libraries(fuzz_mesh PRIVATE slitview_renderer)
slitview_fuzzer(fuzz_quilt_name fuzz_quilt_name.cpp)
target_link_libraries(fuzz_quilt_name PRIVATE slitview_multiview)
slitview_fuzzer(fuzz_frames fuzz_frames.cpp)
target_link_libraries(fuzz_frames PRIVATE slitview_simulator)

add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE slitview_simulator slitview_warnings ZLIB::ZLIB)
set_target_properties(fuzz_make_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
add_custom_target(slitview_fuzzers DEPENDS ${SLITVIEW_FUZZERS} fuzz_make_seeds)
