cmake_minimum_required(VERSION 3.20)
project(enclose VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(ENCLOSE_BUILD_TESTS "Build the tests" ON)
option(ENCLOSE_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(ENCLOSE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ENCLOSE_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; tools/setup.sh --fuzz)" OFF)

# Warnings and sanitizers travel with the project's own targets only.
add_library(enclose_options INTERFACE)
target_compile_features(enclose_options INTERFACE cxx_std_17)
target_compile_options(enclose_options INTERFACE -Wall -Wextra -Wpedantic -Wshadow)
if(ENCLOSE_SANITIZE)
  target_compile_options(enclose_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                                                   -fno-sanitize-recover=undefined)
  target_link_options(enclose_options INTERFACE -fsanitize=address,undefined)
endif()
if(ENCLOSE_FUZZ)
  # Coverage for libFuzzer in every enclose library, the sanitizers as in ENCLOSE_SANITIZE.
  target_compile_options(enclose_options INTERFACE -fsanitize=fuzzer-no-link,address,undefined
                                                   -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(enclose_options INTERFACE -fsanitize=address,undefined)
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

if(ENCLOSE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
elseif(ENCLOSE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
