add_library(enclose_control
  src/barrier.cpp
  src/enclosing_law.cpp
  src/heading_law.cpp)
add_library(enclose::control ALIAS enclose_control)
target_include_directories(enclose_control PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(enclose_control PUBLIC Eigen3::Eigen PRIVATE enclose_options)
target_compile_features(enclose_control PUBLIC cxx_std_17)
