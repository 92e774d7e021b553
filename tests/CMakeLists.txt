include(GoogleTest)

# One gtest program per folder under test; each test case is registered with CTest, but
# for the WHOLE_SUITES, each registered as one CTest test: their cases share benchmark runs
# over a shipped image set, computed once per process (CTest runs each case in a process of
# its own, so registered case by case the path-traced set's 16 cases ran its five
# benchmarks 27 times: 64 s of the Release suite's CPU, four to five times that under the
# sanitizers).
# A fresh clone has no CTest cost data, and CTest -j2 then starts tests in the order they are
# added: these long ones (12-50 s each in Release, whole CLI runs and whole suites) come
# after every gtest case, so the suite ended on one core running the last of them. A cost
# makes CTest start them first and fill both cores' ends with the short cases.
set(kLongTestCost 20)

function(enclose_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;WHOLE_SUITES" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main enclose_options)
  # Unoptimised in Release: the programs' own code is assertions and set-up, the work they
  # measure runs in the libraries (optimised as built); -O0 halves the largest test files'
  # compile time (bag_replay_test.cpp 16 -> 8 s) and the Release suite's CPU time did not
  # move. Not under the sanitizers: there the tests' own pixel loops at -O0 made the ASan
  # suite 341 s against 266 s at the build's -O1 (fresh-clone CI runs of 38ba4e4, bfbba93).
  target_compile_options(${name} PRIVATE $<$<CONFIG:Release>:-O0>)
  # gtest's TEST_F classes derive from fixtures kept file-local; GCC warns of that in an
  # included file, which is what a unity build makes of every source.
  target_compile_options(${name} PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-subobject-linkage>)
  set(filter "")
  foreach(suite ${ARG_WHOLE_SUITES})
    string(APPEND filter "${suite}.*:")
    add_test(NAME ${suite} COMMAND ${name} --gtest_filter=${suite}.*)
    set_tests_properties(${suite} PROPERTIES ENVIRONMENT "ENCLOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR}" TIMEOUT 1500
                                             COST ${kLongTestCost})
  endforeach()
  if(filter)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-${filter}"
                         PROPERTIES ENVIRONMENT "ENCLOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                         PROPERTIES ENVIRONMENT "ENCLOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
  endif()
endfunction()

enclose_add_test(control_test
  SOURCES control/barrier_test.cpp control/lyapunov_test.cpp control/heading_law_test.cpp
  LIBS enclose::control)

find_package(OpenCV 4 REQUIRED COMPONENTS core calib3d)
find_package(OpenCV 4 REQUIRED COMPONENTS core calib3d imgproc imgcodecs)
enclose_add_test(perception_test
  SOURCES perception/camera_test.cpp perception/calibration_test.cpp perception/input_checks_test.cpp perception/edges_test.cpp perception/edge_model_test.cpp perception/shading_free_test.cpp perception/footage_test.cpp perception/ros_messages_test.cpp perception/real_photographs_test.cpp perception/field_calibrations_test.cpp perception/tag_first_look_test.cpp perception/mcap_variants_test.cpp
  LIBS enclose::perception enclose::io nlohmann_json::nlohmann_json opencv_core opencv_calib3d opencv_imgproc opencv_imgcodecs
       apriltag::apriltag apriltag::apriltag-utils)
target_compile_definitions(perception_test PRIVATE ENCLOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# sim in two programs: the tests whose code runs threads (the vision loop's perception
# worker, the step API, replay's perception threads, footage's writers: what the
# ThreadSanitizer stage of .ci/run builds and runs, sim_loop_test), and the rest (sim_test).
enclose_add_test(sim_test
  SOURCES sim/simulation_test.cpp sim/validation_test.cpp sim/image_set_test.cpp sim/perception_system_test.cpp sim/conditions_set_test.cpp sim/sweep_test.cpp sim/csv_output_test.cpp sim/cli_conventions_test.cpp sim/report_page_test.cpp sim/bag_replay_test.cpp sim/cycles_set_test.cpp sim/budget_test.cpp
  LIBS enclose::sim nlohmann_json::nlohmann_json opencv_imgproc opencv_imgcodecs
  WHOLE_SUITES PathTracedSet ConditionsSet ShippedSet CsvOutputs)
enclose_add_test(sim_loop_test
  SOURCES sim/vision_loop_test.cpp sim/step_test.cpp sim/replay_test.cpp sim/replay_threads_test.cpp sim/replay_input_test.cpp sim/output_test.cpp
  LIBS enclose::sim nlohmann_json::nlohmann_json opencv_imgproc opencv_imgcodecs)
foreach(program sim_test sim_loop_test)
  target_compile_definitions(${program} PRIVATE ENCLOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                ENCLOSE_CLI="$<TARGET_FILE:enclose>")
  add_dependencies(${program} enclose)
endforeach()

# The jobs through the libraries alone, no CLI: dataset make, edge-bench, replay.
enclose_add_test(jobs_test
  SOURCES jobs/jobs_test.cpp
  LIBS enclose::jobs enclose::sim yaml-cpp)
target_compile_definitions(jobs_test PRIVATE ENCLOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The sweep's Slurm backend on a real single-node cluster it starts and stops itself
# (skipped, exit 77, without root or without slurm-wlm and munge).
add_test(NAME SweepSlurm.SingleNodeClusterRunsAJobArray
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep/slurm_cluster_test.sh $<TARGET_FILE:enclose> ${PROJECT_SOURCE_DIR})
set_tests_properties(SweepSlurm.SingleNodeClusterRunsAJobArray PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 400
                                                                          COST ${kLongTestCost})

if(ENCLOSE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(sim_bench bench/sim_bench.cpp)
  target_link_libraries(sim_bench PRIVATE enclose::sim benchmark::benchmark enclose_options)
  target_compile_definitions(sim_bench PRIVATE ENCLOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_executable(render_bench bench/render_bench.cpp)
  target_link_libraries(render_bench PRIVATE enclose::render benchmark::benchmark enclose_options)
  add_executable(vision_bench bench/vision_bench.cpp)
  target_link_libraries(vision_bench PRIVATE enclose::sim benchmark::benchmark enclose_options)
  target_compile_definitions(vision_bench PRIVATE ENCLOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_executable(replay_bench bench/replay_bench.cpp)
  target_link_libraries(replay_bench PRIVATE enclose::io enclose::sim benchmark::benchmark enclose_options)
  target_compile_definitions(replay_bench PRIVATE ENCLOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_executable(perception_bench bench/perception_bench.cpp)
  target_link_libraries(perception_bench PRIVATE enclose::perception enclose::render opencv_imgproc
                                                 benchmark::benchmark enclose_options)
endif()

find_package(OpenCV 4 REQUIRED COMPONENTS core calib3d imgproc)
enclose_add_test(render_test
  SOURCES render/render_test.cpp
  LIBS enclose::render enclose::perception opencv_core opencv_calib3d opencv_imgproc)
# The projection and warp tests read the renderer's internal render-target maths.
target_include_directories(render_test PRIVATE ${PROJECT_SOURCE_DIR}/render/src)

# The fuzz targets' seeds and saved findings, replayed (tests/fuzz/README.md).
add_subdirectory(fuzz)

# The fault corpus (tests/faults/fault_corpus.py): bad inputs and faults through the real
# CLI, one test per input kind so that they run in parallel.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
foreach(kind options scenario dataset-spec labels calibration telemetry times footage neighbour sweep-spec output
             signals)
  add_test(NAME FaultCorpus.${kind}
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/faults/fault_corpus.py $<TARGET_FILE:enclose>
                   ${PROJECT_SOURCE_DIR} --kind ${kind})
  set_tests_properties(FaultCorpus.${kind} PROPERTIES TIMEOUT 1200 COST ${kLongTestCost})
endforeach()

# Durability as SQLite tests I/O (tests/faults/durability.py): each command with its k-th
# write, fsync, rename or close failing, or killed there, for k over its calls; one test
# per command so that they run in parallel. The shim is plain C, built without the
# sanitizers (an LD_PRELOAD library ahead of ASan's runtime is refused): Release only.
enable_language(C)
add_library(enclose_fail_io SHARED faults/fail_io.c)
target_link_libraries(enclose_fail_io PRIVATE ${CMAKE_DL_LIBS})
set_target_properties(enclose_fail_io PROPERTIES C_STANDARD 11)
# The suite fails each kind of call at 4 of its calls (the first, the last and 2 spread
# between: every call where a command makes 4 or fewer; 6 until CI's 30 minutes: the ten
# tests summed 163 s with 4, 199-228 s with 6, measured at stop 48); the long sweep, 12 of
# each, runs with -DENCLOSE_LONG_CHECKS=ON as the Durability.long.* tests (ctest -L long).
option(ENCLOSE_LONG_CHECKS "Also register the long fault sweeps (Durability.long.*, label long)" OFF)
set(durability_runs suite)
if(ENCLOSE_LONG_CHECKS)
  list(APPEND durability_runs long)
endif()
foreach(run ${durability_runs})
  if(run STREQUAL "suite")
    set(prefix Durability)
    set(max_k 4)
  else()
    set(prefix Durability.long)
    set(max_k 12)
  endif()
  foreach(command run replay dataset-make footage-make footage-make-mcap edge-bench sweep render)
    add_test(NAME ${prefix}.${command}
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/faults/durability.py $<TARGET_FILE:enclose>
                     ${PROJECT_SOURCE_DIR} $<TARGET_FILE:enclose_fail_io> --command ${command} --max-k ${max_k})
    set_tests_properties(${prefix}.${command} PROPERTIES TIMEOUT 2400 LABELS ${run} COST ${kLongTestCost})
  endforeach()
  # The same where the file system has no O_TMPFILE (the shim refuses it): the named
  # temporaries' paths, row files and whole files both.
  foreach(command run dataset-make)
    add_test(NAME ${prefix}.${command}.WithoutTmpfile
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/faults/durability.py $<TARGET_FILE:enclose>
                     ${PROJECT_SOURCE_DIR} $<TARGET_FILE:enclose_fail_io> --command ${command} --no-tmpfile
                     --max-k ${max_k})
    set_tests_properties(${prefix}.${command}.WithoutTmpfile PROPERTIES TIMEOUT 2400 LABELS ${run}
                                                                        COST ${kLongTestCost})
  endforeach()
endforeach()

# The simulation core without the vision layer: a program built against enclose::sim_core
# alone runs a paper scenario, and neither maps nor loads (dlopen included) any GL,
# OpenCV, AprilTag, FFmpeg or bag library.
add_executable(ideal_only core/ideal_only_main.cpp)
target_link_libraries(ideal_only PRIVATE enclose::sim_core enclose_options)
add_test(NAME Core.IdealOnlyProgramRunsAPaperScenario
         COMMAND ideal_only ${PROJECT_SOURCE_DIR}/datasets/scenarios/paper_matlab.yaml)
set_tests_properties(Core.IdealOnlyProgramRunsAPaperScenario PROPERTIES
  PASS_REGULAR_EXPRESSION "\"violated_safety\": false")
add_test(NAME Core.IdealOnlyProgramLoadsNoGlOpenCvOrBagLibrary
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/core/loads_no_heavy_library.sh $<TARGET_FILE:ideal_only>
                 ${PROJECT_SOURCE_DIR}/datasets/scenarios/paper_matlab.yaml)

# The installed package: a project outside enclose builds against it (find_package).
add_test(NAME Package.AConsumerBuildsAgainstTheInstalledTree
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/consumer/build_consumer.sh ${PROJECT_BINARY_DIR}
                 ${CMAKE_CURRENT_SOURCE_DIR}/consumer ${CMAKE_CURRENT_SOURCE_DIR}/core/loads_no_heavy_library.sh)
set_tests_properties(Package.AConsumerBuildsAgainstTheInstalledTree PROPERTIES TIMEOUT 600)

# The house: the architecture picture in the README is what the CMakeLists draw.
add_test(NAME House.ArchitecturePictureIsCurrent
         COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/tools/draw_architecture.py --check)
# The size rules (no function over 100 lines, no file over 800, no include cycle) and no
# two file-local helpers of one name in a folder (a unity batch would overload them), on
# the tree; and that rule's own check finds a planted pair.
add_test(NAME House.SizesAndFileLocalNamesHold
         COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/tools/house_sizes.py --check ${PROJECT_SOURCE_DIR})
add_test(NAME House.FileLocalHelpersAUnityBatchWouldOverloadAreFound
         COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/house/unity_clash_test.py
                 ${PROJECT_SOURCE_DIR}/tools/house_sizes.py)
