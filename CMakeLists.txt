cmake_minimum_required(VERSION 3.20)
project(enclose VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)  # for clang-tidy (tools/lint.sh --tidy)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(ENCLOSE_BUILD_TESTS "Build the tests" ON)
option(ENCLOSE_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(ENCLOSE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ENCLOSE_FUZZ "Also build the libFuzzer targets of tests/fuzz (clang; implies ENCLOSE_SANITIZE)" OFF)
option(ENCLOSE_TSAN "Build with ThreadSanitizer" OFF)
option(ENCLOSE_UNITY_BUILD "Compile each target's sources six to a translation unit (a fresh build in about 60% of the time; an edit recompiles its six)" ON)

# A fresh build's time is the compiler generating the same inline code of the same headers
# (CLI11, yaml-cpp, nlohmann-json, Eigen, OpenCV, gtest) once per source file: the CLI's 12
# files took 103 s of CPU, 40 s as two batches. Batches of six keep two cores busy to the
# end. File-local names must then differ between the files of one target (a clash is a
# compile error; where two differ only in their parameter types, the better match would
# be called silently, so each file's helpers have names of their own: tools/house_sizes.py
# lists any two that do not, CTest's House.SizesAndFileLocalNamesHold). The renderer is
# compiled file by file: GL/osmesa.h and GL/glcorearb.h cannot share a translation unit.
if(ENCLOSE_UNITY_BUILD)
  set(CMAKE_UNITY_BUILD ON)
  set(CMAKE_UNITY_BUILD_BATCH_SIZE 6)
endif()

# Warnings and sanitizers travel with the project's own targets only.
add_library(enclose_options INTERFACE)
target_compile_features(enclose_options INTERFACE cxx_std_17)
target_compile_options(enclose_options INTERFACE -Wall -Wextra -Wpedantic -Wshadow)
if(ENCLOSE_SANITIZE OR ENCLOSE_FUZZ)
  target_compile_options(enclose_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                                                   -fno-sanitize-recover=undefined)
  target_link_options(enclose_options INTERFACE -fsanitize=address,undefined)
endif()
# With ENCLOSE_FUZZ the libraries that parse outside input (and the fuzz targets) also carry
# libFuzzer's coverage hooks, so one build serves the sanitized test suite and the fuzz
# targets (ASan provides the hooks' default bodies for ordinary programs). Only those: the
# hooks' comparison tracing is a call per compare, and in the renderer's and perception's
# per-pixel loops it was most of the sanitized suite's time, feedback no parser needs.
function(enclose_parses_input target)
  if(ENCLOSE_FUZZ)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link)
  endif()
endfunction()
if(ENCLOSE_TSAN)
  target_compile_options(enclose_options INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(enclose_options INTERFACE -fsanitize=thread)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
# Found once here: its exported targets may not be defined twice.
find_package(apriltag REQUIRED)

add_subdirectory(control)
add_subdirectory(perception)
add_subdirectory(render)
add_subdirectory(sim)
add_subdirectory(tools)

# The installed package: libraries, headers, the CLI, the data it defaults to and its
# plotting scripts (share/enclose), and find_package(enclose CONFIG).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
foreach(lib options control camera perception io config render_scene render sim_core sim_vision sim_eval sim jobs)
  set_target_properties(enclose_${lib} PROPERTIES EXPORT_NAME ${lib})
endforeach()
install(TARGETS enclose_options enclose_control enclose_camera enclose_perception enclose_io enclose_config
                enclose_render_scene enclose_render
                enclose_sim_core enclose_sim_vision enclose_sim_eval enclose_sim enclose_jobs
        EXPORT encloseTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
foreach(dir control perception perception/io render sim sim/config tools/jobs)
  install(DIRECTORY ${dir}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endforeach()
install(TARGETS enclose RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY datasets/scenarios datasets/footage datasets/image_sets datasets/sweeps
        DESTINATION ${CMAKE_INSTALL_DATADIR}/enclose/datasets)
install(FILES tools/plot_run.py tools/plot_edge_bench.py tools/plot_sweep.py tools/plot_replay.py tools/plot_budget.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/enclose/tools)
install(EXPORT encloseTargets NAMESPACE enclose:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/enclose)
configure_package_config_file(cmake/encloseConfig.cmake.in ${PROJECT_BINARY_DIR}/encloseConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/enclose)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/encloseConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/encloseConfig.cmake ${PROJECT_BINARY_DIR}/encloseConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/enclose)

if(ENCLOSE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
elseif(ENCLOSE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
