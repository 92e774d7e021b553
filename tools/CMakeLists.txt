add_executable(enclose enclose_main.cpp run_command.cpp)
target_link_libraries(enclose PRIVATE enclose::sim CLI11::CLI11 nlohmann_json::nlohmann_json enclose_options)
target_compile_definitions(enclose PRIVATE ENCLOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The binary sits at the build root so the README's commands stay short.
set_target_properties(enclose PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
