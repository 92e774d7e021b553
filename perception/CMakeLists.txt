add_library(enclose_perception
  src/camera.cpp
  src/calibration.cpp)
add_library(enclose::perception ALIAS enclose_perception)
target_include_directories(enclose_perception PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
find_package(OpenCV 4 REQUIRED COMPONENTS core)
target_link_libraries(enclose_perception PUBLIC Eigen3::Eigen PRIVATE opencv_core yaml-cpp enclose_options)
target_compile_features(enclose_perception PUBLIC cxx_std_17)
