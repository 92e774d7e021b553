find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
# The build's version: what --resume compares a finished run against.
execute_process(COMMAND git describe --always --dirty --tags WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE ENCLOSE_GIT_DESCRIBE OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT ENCLOSE_GIT_DESCRIBE)
  set(ENCLOSE_GIT_DESCRIBE "unknown")
endif()
add_subdirectory(jobs)
add_executable(enclose enclose_main.cpp run_command.cpp image_commands.cpp edge_bench_command.cpp vision_video.cpp render_process.cpp footage_commands.cpp replay_command.cpp sweep_command.cpp budget_command.cpp cli_conventions.cpp run_bag.cpp)
target_link_libraries(enclose PRIVATE enclose::jobs enclose::sim opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio CLI11::CLI11 nlohmann_json::nlohmann_json enclose_options)
target_compile_definitions(enclose PRIVATE ENCLOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                           ENCLOSE_VERSION="${PROJECT_VERSION}-${ENCLOSE_GIT_DESCRIBE}")
# The binary sits at the build root so the README's commands stay short.
set_target_properties(enclose PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
