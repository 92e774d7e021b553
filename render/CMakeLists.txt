find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(PkgConfig REQUIRED)
# OSMesa and EGL are linked only for their context entry points; GL itself is reached
# through each context's GetProcAddress (see gl_context.hpp).
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)

add_library(enclose_render
  src/gl_context.cpp
  src/gl_api.cpp
  src/shaders.cpp
  src/render_target.cpp
  src/renderer.cpp
  src/geometry.cpp
  src/scene.cpp
  src/world.cpp
  src/ground_truth.cpp
  src/degrade.cpp)
add_library(enclose::render ALIAS enclose_render)
target_include_directories(enclose_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(enclose_render
  PUBLIC enclose::perception Eigen3::Eigen opencv_core
  PRIVATE opencv_imgproc opencv_imgcodecs apriltag::apriltag apriltag::apriltag-utils PkgConfig::OSMESA PkgConfig::EGL enclose_options)
target_compile_features(enclose_render PUBLIC cxx_std_17)
