# One fuzz target per parser of outside input (README.md here). Every build has a replay
# program per target that runs it on its seed corpus and its saved findings as an
# ordinary test; with ENCLOSE_FUZZ (clang) each is also a libFuzzer program.
set(enclose_fuzz_targets scenario image_set_spec labels calibration telemetry bag)
set(enclose_fuzz_lib_scenario enclose::sim)
set(enclose_fuzz_lib_image_set_spec enclose::sim)
set(enclose_fuzz_lib_labels enclose::sim)
set(enclose_fuzz_lib_calibration enclose::io)
set(enclose_fuzz_lib_telemetry enclose::io)
set(enclose_fuzz_lib_bag enclose::io)
# Extra seeds kept elsewhere in the repository (the shipped files are valid inputs).
set(enclose_fuzz_extra_scenario ${PROJECT_SOURCE_DIR}/datasets/scenarios)
set(enclose_fuzz_extra_image_set_spec ${PROJECT_SOURCE_DIR}/datasets/image_sets/edges_small.yaml)
set(enclose_fuzz_extra_labels ${PROJECT_SOURCE_DIR}/datasets/image_sets/edges_small/labels.jsonl)
set(enclose_fuzz_extra_calibration ${PROJECT_SOURCE_DIR}/datasets/footage/sample/camera.yaml)
set(enclose_fuzz_extra_telemetry ${PROJECT_SOURCE_DIR}/datasets/footage/sample/telemetry.csv)
set(enclose_fuzz_extra_bag)

foreach(target ${enclose_fuzz_targets})
  set(seeds ${CMAKE_CURRENT_SOURCE_DIR}/seeds/${target} ${enclose_fuzz_extra_${target}})
  set(regressions ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${target})
  if(ENCLOSE_FUZZ)
    add_executable(fuzz_${target} fuzz_${target}.cpp)
    target_link_libraries(fuzz_${target} PRIVATE ${enclose_fuzz_lib_${target}} enclose_options)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
    # Read by tools/run_fuzzers.sh: where this target's seeds and findings live.
    file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/fuzz_${target}.inputs "${regressions};${seeds}\n")
  endif()
  if(ENCLOSE_BUILD_TESTS)
    add_executable(fuzz_${target}_replay fuzz_${target}.cpp replay_main.cpp)
    target_link_libraries(fuzz_${target}_replay PRIVATE ${enclose_fuzz_lib_${target}} enclose_options)
    add_test(NAME Fuzz.${target}.SeedsAndSavedFindings COMMAND fuzz_${target}_replay ${seeds} ${regressions})
  endif()
endforeach()
