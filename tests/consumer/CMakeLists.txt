# A project outside enclose that uses the installed package (tests/CMakeLists.txt builds
# it against a fresh install): the ideal loop through enclose::control and
# enclose::sim_core, and the camera model through enclose::camera; build_consumer.sh
# checks that it loads no OpenCV, GL or bag library.
cmake_minimum_required(VERSION 3.20)
project(enclose_consumer LANGUAGES CXX)
find_package(enclose CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE enclose::control enclose::sim_core enclose::camera)
target_compile_definitions(consumer PRIVATE ENCLOSE_DATA_DIR="${enclose_DATA_DIR}")
