# Reading configuration text: the checks every reader applies to what a file holds
# (finite numbers, UTF-8, duplicate keys, printable excerpts for messages), scalar
# expressions (pi/3, 7 deg) and the one error type they throw. yaml-cpp only: the simulation core, io and the jobs share it.
add_library(enclose_config src/input_checks.cpp src/scalar_expression.cpp)
add_library(enclose::config ALIAS enclose_config)
target_include_directories(enclose_config PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(enclose_config PUBLIC yaml-cpp PRIVATE enclose_options)
target_compile_features(enclose_config PUBLIC cxx_std_17)
enclose_parses_input(enclose_config)
