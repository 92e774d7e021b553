add_library(enclose_perception
  src/camera.cpp)
add_library(enclose::perception ALIAS enclose_perception)
target_include_directories(enclose_perception PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(enclose_perception PUBLIC Eigen3::Eigen PRIVATE enclose_options)
target_compile_features(enclose_perception PUBLIC cxx_std_17)
