find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(PkgConfig REQUIRED)
# OSMesa and EGL are linked only for their context entry points; GL itself is reached
# through each context's GetProcAddress (see gl_context.hpp).
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)

# The scene description and everything computed from it without drawing (the renderer's
# settings, the world and camera views, ground truth, the degradations' settings, the
# render target's geometry): what loaders and the simulation core need, with no OpenGL
# and no OpenCV.
add_library(enclose_render_scene
  src/renderer_options.cpp
  src/render_target.cpp
  src/geometry.cpp
  src/scene.cpp
  src/scene_checks.cpp
  src/world.cpp
  src/ground_truth.cpp
  src/degradations.cpp)
add_library(enclose::render_scene ALIAS enclose_render_scene)
target_include_directories(enclose_render_scene PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(enclose_render_scene
  PUBLIC enclose::camera Eigen3::Eigen
  PRIVATE enclose_options)
target_compile_features(enclose_render_scene PUBLIC cxx_std_17)

# The renderer: OSMesa / EGL contexts, shaders, drawing, the distortion warp, and the
# camera image's degradations.
add_library(enclose_render
  src/gl_context.cpp
  src/gl_api.cpp
  src/shaders.cpp
  src/renderer.cpp
  src/distortion_warp.cpp
  src/degrade.cpp)
add_library(enclose::render ALIAS enclose_render)
target_link_libraries(enclose_render
  PUBLIC enclose::render_scene opencv_core
  PRIVATE opencv_imgproc opencv_imgcodecs apriltag::apriltag apriltag::apriltag-utils PkgConfig::OSMESA PkgConfig::EGL enclose_options)
target_compile_features(enclose_render PUBLIC cxx_std_17)
# File by file under ENCLOSE_UNITY_BUILD: gl_context.cpp's GL/osmesa.h brings GL/gl.h, whose
# GL 1.1 guard makes GL/glcorearb.h (gl_api.hpp) skip the entry points gl_api.hpp names.
set_target_properties(enclose_render PROPERTIES UNITY_BUILD OFF)
