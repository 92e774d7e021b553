# The jobs: what the CLI's commands do, as library calls a program or a test makes without
# the command line. Their outputs are never lost or silently wrong (output_files.hpp).
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
add_library(enclose_jobs src/output_files.cpp src/output_level.cpp src/dataset_make.cpp src/run_folder.cpp)
add_library(enclose::jobs ALIAS enclose_jobs)
target_include_directories(enclose_jobs PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(enclose_jobs
  PUBLIC enclose::sim opencv_core opencv_videoio nlohmann_json::nlohmann_json
  PRIVATE opencv_imgproc opencv_imgcodecs enclose_options)
target_compile_features(enclose_jobs PUBLIC cxx_std_17)
