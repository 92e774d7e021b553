# A project outside enclose that uses the installed package (tests/CMakeLists.txt builds
# it against a fresh install): the ideal loop through enclose::sim_core, and the camera
# model through enclose::perception.
cmake_minimum_required(VERSION 3.20)
project(enclose_consumer LANGUAGES CXX)
find_package(enclose CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE enclose::sim_core enclose::perception)
target_compile_definitions(consumer PRIVATE ENCLOSE_DATA_DIR="${enclose_DATA_DIR}")
