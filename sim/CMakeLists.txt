find_package(Threads REQUIRED)  # the vision loop's perception worker
add_library(enclose_sim
  src/model.cpp
  src/dynamics.cpp
  src/simulator.cpp
  src/formation.cpp
  src/metrics.cpp
  src/scenario.cpp
  src/report.cpp
  src/vision.cpp
  src/image_set.cpp
  src/image_set_reader.cpp
  src/edge_bench.cpp
  src/vision_source.cpp
  src/rendered_footage.cpp
  src/sweep.cpp)
add_library(enclose::sim ALIAS enclose_sim)
target_include_directories(enclose_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(enclose_sim
  PUBLIC enclose::control enclose::render enclose::perception Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE yaml-cpp opencv_imgproc Threads::Threads enclose_options)
target_compile_features(enclose_sim PUBLIC cxx_std_17)
