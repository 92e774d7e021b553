find_package(Threads REQUIRED)  # the vision loop's perception worker
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc)

add_subdirectory(config)

# Three libraries along the data flow (sim/README.md):
# the core: model, state, dynamics, integrators, the measurement-source interface and the
# ideal source, metrics, reports, scenario loading. The camera and scene are part of a
# scenario, so their descriptions come from enclose::camera and enclose::render_scene,
# which are pure geometry: no OpenCV, no OpenGL, no bag or image library here (a
# calibration file is read through the FileReaders a vision program passes in).
add_library(enclose_sim_core
  src/model.cpp
  src/state.cpp
  src/dynamics.cpp
  src/measurement_source.cpp
  src/neighbour_link.cpp
  src/bearing_estimator.cpp
  src/laws.cpp
  src/simulator.cpp
  src/formation.cpp
  src/metrics.cpp
  src/scenario.cpp
  src/initial_layout.cpp
  src/report.cpp
  src/columns.cpp
  src/vision_config.cpp)
add_library(enclose::sim_core ALIAS enclose_sim_core)
target_include_directories(enclose_sim_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(enclose_sim_core
  PUBLIC enclose::control enclose::camera enclose::render_scene enclose::config Eigen3::Eigen
         nlohmann_json::nlohmann_json
  PRIVATE yaml-cpp enclose_options)
target_compile_features(enclose_sim_core PUBLIC cxx_std_17)
enclose_parses_input(enclose_sim_core)

# The vision layer: the camera loop (render -> perception) as a measurement source, and
# rendered footage.
add_library(enclose_sim_vision
  src/vision_source.cpp
  src/rendered_footage.cpp
  src/replay.cpp
  src/replay_input.cpp
  src/replay_config.cpp
  src/vision_readers.cpp)
add_library(enclose::sim_vision ALIAS enclose_sim_vision)
target_link_libraries(enclose_sim_vision
  PUBLIC enclose::sim_core enclose::render enclose::perception enclose::io
  PRIVATE opencv_imgproc yaml-cpp Threads::Threads enclose_options)
enclose_parses_input(enclose_sim_vision)  # replay's inputs and telemetry

# Evaluation: image sets and the edge benchmark, parameter studies (sweeps run vision
# scenarios too).
add_library(enclose_sim_eval
  src/image_set.cpp
  src/image_set_reader.cpp
  src/edge_bench.cpp
  src/sweep.cpp
  src/budget.cpp)
add_library(enclose::sim_eval ALIAS enclose_sim_eval)
target_link_libraries(enclose_sim_eval
  PUBLIC enclose::sim_vision
  PRIVATE yaml-cpp opencv_imgproc enclose_options)
enclose_parses_input(enclose_sim_eval)  # image-set specs, labels, sweep files

# All of sim, for programs that want everything (the CLI, the tests).
add_library(enclose_sim INTERFACE)
add_library(enclose::sim ALIAS enclose_sim)
target_link_libraries(enclose_sim INTERFACE enclose::sim_core enclose::sim_vision enclose::sim_eval)
