#pragma once
/// @file
/// Headless OpenGL contexts behind one small interface. Two backends: OSMesa (the
/// default; Mesa's llvmpipe in the process, no display, no GPU) and EGL surfaceless
/// (EGL_MESA_platform_surfaceless), which keeps working on Mesa >= 25.1 where OSMesa is
/// gone and is how the same code runs on a GPU.
///
/// The renderer never calls a gl* symbol directly: every entry point is fetched from
/// the context's own GetProcAddress into a GlApi table. That keeps libOSMesa's and
/// GLVND's exported gl* symbols from colliding when both backends live in one binary.

#include <memory>
#include <stdexcept>
#include <string>

#include "enclose/render/renderer_options.hpp"

namespace enclose::render {

/// Raised when a context cannot be created or a GL call fails; the message is one line.
class GlError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A current-able core-profile (>= 3.3) context. Rendering goes to framebuffer objects
/// the renderer owns, so neither backend needs a window-system surface.
class GlContext {
 public:
  virtual ~GlContext() = default;
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  /// Makes this context current on the calling thread.
  virtual void make_current() = 0;
  /// The address of a GL entry point, or nullptr.
  virtual void* proc_address(const char* name) const = 0;
  virtual Backend backend() const = 0;

 protected:
  GlContext() = default;
};

/// Creates and makes current a context of the given backend; throws GlError with the
/// reason (library missing, no core profile, ...) if it cannot.
std::unique_ptr<GlContext> create_context(Backend backend);

/// Whether create_context(backend) succeeds on this machine (tries it once, cached).
bool backend_available(Backend backend);

}  // namespace enclose::render
