#include "enclose/render/gl_context.hpp"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/osmesa.h>

#include <map>
#include <mutex>
#include <cstdio>
#include <string>

namespace enclose::render {

namespace {

constexpr int kCoreMajor = 3, kCoreMinor = 3;

class OsmesaContext final : public GlContext {
 public:
  OsmesaContext() {
    const int attribs[] = {OSMESA_FORMAT,
                           OSMESA_RGBA,
                           OSMESA_DEPTH_BITS,
                           0,
                           OSMESA_PROFILE,
                           OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION,
                           kCoreMajor,
                           OSMESA_CONTEXT_MINOR_VERSION,
                           kCoreMinor,
                           0};
    context_ = OSMesaCreateContextAttribs(attribs, nullptr);
    if (!context_) throw GlError("OSMesa: cannot create a core-profile 3.3 context (is libosmesa6 installed?)");
    make_current();
  }
  ~OsmesaContext() override { OSMesaDestroyContext(context_); }

  void make_current() override {
    // OSMesa wants a colour buffer to be current; all drawing goes to the renderer's FBOs.
    if (!OSMesaMakeCurrent(context_, dummy_, GL_UNSIGNED_BYTE, 1, 1)) throw GlError("OSMesa: OSMesaMakeCurrent failed");
  }
  void* proc_address(const char* name) const override { return reinterpret_cast<void*>(OSMesaGetProcAddress(name)); }
  Backend backend() const override { return Backend::osmesa; }

 private:
  OSMesaContext context_ = nullptr;
  unsigned char dummy_[4] = {0, 0, 0, 0};
};

class EglContext final : public GlContext {
 public:
  EglContext() {
    display_ = eglGetPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (display_ == EGL_NO_DISPLAY)
      throw GlError("EGL: no surfaceless platform display (EGL_MESA_platform_surfaceless)");
    EGLint major = 0, minor = 0;
    if (!eglInitialize(display_, &major, &minor))
      throw GlError("EGL: eglInitialize failed on the surfaceless platform (error 0x" + hex(eglGetError()) + ")");
    const char* ext = eglQueryString(display_, EGL_EXTENSIONS);
    if (!ext || std::string(ext).find("EGL_KHR_surfaceless_context") == std::string::npos) {
      eglTerminate(display_);
      throw GlError("EGL: the display lacks EGL_KHR_surfaceless_context");
    }
    if (!eglBindAPI(EGL_OPENGL_API)) {
      eglTerminate(display_);
      throw GlError("EGL: desktop OpenGL is not available (eglBindAPI failed)");
    }
    const EGLint attribs[] = {EGL_CONTEXT_MAJOR_VERSION,
                              kCoreMajor,
                              EGL_CONTEXT_MINOR_VERSION,
                              kCoreMinor,
                              EGL_CONTEXT_OPENGL_PROFILE_MASK,
                              EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                              EGL_NONE};
    context_ = eglCreateContext(display_, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attribs);
    if (context_ == EGL_NO_CONTEXT) {
      const EGLint err = eglGetError();
      eglTerminate(display_);
      throw GlError("EGL: cannot create a core-profile 3.3 context (error 0x" + hex(err) + ")");
    }
    make_current();
  }
  ~EglContext() override {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display_, context_);
    eglTerminate(display_);
  }

  void make_current() override {
    if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_))
      throw GlError("EGL: eglMakeCurrent failed (error 0x" + hex(eglGetError()) + ")");
  }
  void* proc_address(const char* name) const override { return reinterpret_cast<void*>(eglGetProcAddress(name)); }
  Backend backend() const override { return Backend::egl; }

 private:
  static std::string hex(EGLint v) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%x", static_cast<unsigned>(v));
    return buf;
  }
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
};

}  // namespace

std::unique_ptr<GlContext> create_context(Backend backend) {
  if (backend == Backend::osmesa) return std::make_unique<OsmesaContext>();
  return std::make_unique<EglContext>();
}

bool backend_available(Backend backend) {
  static std::mutex mutex;
  static std::map<Backend, bool> known;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = known.find(backend);
  if (it != known.end()) return it->second;
  bool ok = true;
  try {
    create_context(backend);
  } catch (const GlError&) { ok = false; }
  return known[backend] = ok;
}

}  // namespace enclose::render
