find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
add_executable(enclose enclose_main.cpp run_command.cpp image_commands.cpp edge_bench_command.cpp vision_video.cpp footage_commands.cpp)
target_link_libraries(enclose PRIVATE enclose::sim opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio CLI11::CLI11 nlohmann_json::nlohmann_json enclose_options)
target_compile_definitions(enclose PRIVATE ENCLOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The binary sits at the build root so the README's commands stay short.
set_target_properties(enclose PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
