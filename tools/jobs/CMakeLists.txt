# The jobs: what the CLI's commands do, as library calls a program or a test makes without
# the command line. Their outputs are never lost or silently wrong (output_files.hpp).
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET libavcodec libavformat libavutil libswscale)
add_library(enclose_jobs
  src/output_files.cpp
  src/output_level.cpp
  src/figures.cpp      # data files and the plotting scripts
  src/report_page.cpp  # report.html
  src/run_folder.cpp
  src/run.cpp
  src/dataset_make.cpp
  src/footage_make.cpp
  src/edge_bench.cpp
  src/replay.cpp
  src/sweep_folder.cpp
  src/h264_writer.cpp)  # the videos for people: H.264 through FFmpeg (h264_writer.hpp says why)
add_library(enclose::jobs ALIAS enclose_jobs)
target_include_directories(enclose_jobs PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(enclose_jobs
  PUBLIC enclose::sim opencv_core opencv_videoio nlohmann_json::nlohmann_json
  PRIVATE opencv_imgproc opencv_imgcodecs PkgConfig::FFMPEG yaml-cpp enclose_options)
target_compile_features(enclose_jobs PUBLIC cxx_std_17)
# Where data_dir() falls back to outside an installed tree (figures.hpp),
# and the build's version (sweep.hpp's build_version, from tools/CMakeLists.txt).
target_compile_definitions(enclose_jobs PRIVATE ENCLOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                ENCLOSE_VERSION="${PROJECT_VERSION}-${ENCLOSE_GIT_DESCRIBE}")
