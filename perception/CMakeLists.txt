find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio)
# ROS 2 bags: MCAP chunk compression, CRCs, and the sqlite3 storage (Debian's packages).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
find_package(SQLite3 REQUIRED)
find_package(ZLIB REQUIRED)

add_library(enclose_perception
  src/camera.cpp
  src/calibration.cpp
  src/image_io.cpp
  src/tags.cpp
  src/edges.cpp
  src/shading_free.cpp
  src/target.cpp
  src/telemetry.cpp
  src/frame_source.cpp
  src/input_checks.cpp
  src/mcap.cpp
  src/ros_messages.cpp
  src/bag.cpp)
add_library(enclose::perception ALIAS enclose_perception)
target_include_directories(enclose_perception PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(enclose_perception
  PUBLIC Eigen3::Eigen opencv_core yaml-cpp
  PRIVATE opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_videoio apriltag::apriltag PkgConfig::ZSTD PkgConfig::LZ4
          SQLite::SQLite3 ZLIB::ZLIB enclose_options)
target_compile_features(enclose_perception PUBLIC cxx_std_17)
