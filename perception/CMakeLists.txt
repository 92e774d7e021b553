find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio)

add_library(enclose_perception
  src/camera.cpp
  src/calibration.cpp
  src/image_io.cpp
  src/tags.cpp
  src/edges.cpp
  src/target.cpp
  src/telemetry.cpp
  src/frame_source.cpp
  src/input_checks.cpp)
add_library(enclose::perception ALIAS enclose_perception)
target_include_directories(enclose_perception PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(enclose_perception
  PUBLIC Eigen3::Eigen opencv_core yaml-cpp
  PRIVATE opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_videoio apriltag::apriltag enclose_options)
target_compile_features(enclose_perception PUBLIC cxx_std_17)
