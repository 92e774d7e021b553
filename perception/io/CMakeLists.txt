find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
# ROS 2 bags: MCAP chunk compression, CRCs, and the sqlite3 storage (Debian's packages).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
find_package(SQLite3 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(BZip2 REQUIRED)  # ROS 1 bags' bz2 chunks

# Every file and bag format perception's input comes in: calibration files, image files,
# telemetry, frame sources (image folders, videos, bags), MCAP / rosbag2 and their
# message encodings, ROS 1 bags, the MCAP writer. It hands perception frames and camera models.
add_library(enclose_io
  src/calibration.cpp
  src/image_files.cpp
  src/telemetry.cpp
  src/frame_source.cpp
  src/chunk_compression.cpp
  src/mcap.cpp
  src/ros1_bag.cpp
  src/ros_messages.cpp
  src/bag.cpp)
add_library(enclose::io ALIAS enclose_io)
target_include_directories(enclose_io PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(enclose_io
  PUBLIC enclose::perception enclose::config opencv_core
  PRIVATE opencv_imgproc opencv_imgcodecs opencv_videoio yaml-cpp PkgConfig::ZSTD PkgConfig::LZ4 SQLite::SQLite3
          ZLIB::ZLIB BZip2::BZip2 enclose_options)
target_compile_features(enclose_io PUBLIC cxx_std_17)
enclose_parses_input(enclose_io)
