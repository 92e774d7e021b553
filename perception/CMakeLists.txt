find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc calib3d)

# The camera model (intrinsics, lens distortion, projection) and angle helpers: pure
# geometry on Eigen. Scenario validation (Remark 1's field of view), the scene
# description and perception all share it, so it is a library of its own that loads
# nothing else.
add_library(enclose_camera src/camera.cpp)
add_library(enclose::camera ALIAS enclose_camera)
target_include_directories(enclose_camera PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(enclose_camera PUBLIC Eigen3::Eigen PRIVATE enclose_options)
target_compile_features(enclose_camera PUBLIC cxx_std_17)

# Perception's algorithms only: tags, the edge model, target acquisition and tracking,
# bearings. It takes images and structs, never file names (enclose::io reads files).
add_library(enclose_perception
  src/image.cpp
  src/tags.cpp
  src/edges.cpp
  src/edge_model.cpp
  src/edge_line_fit.cpp
  src/coat_rim.cpp
  src/shading_free.cpp
  src/target.cpp
  src/target_measure.cpp
  src/target_silhouette.cpp
  src/target_check.cpp)
add_library(enclose::perception ALIAS enclose_perception)
target_link_libraries(enclose_perception
  PUBLIC enclose::camera Eigen3::Eigen opencv_core
  PRIVATE opencv_imgproc opencv_calib3d apriltag::apriltag enclose_options)
target_compile_features(enclose_perception PUBLIC cxx_std_17)

add_subdirectory(io)
