#include "gl_api.hpp"

#include <cstdio>
#include <string>

namespace enclose::render {

void GlApi::load(const GlContext& context) {
#define ENCLOSE_GL_LOAD(type, name)                                \
  name = reinterpret_cast<type>(context.proc_address("gl" #name)); \
  if (!(name)) throw GlError(std::string(backend_name(context.backend())) + ": GL entry point gl" #name " missing");
  ENCLOSE_GL_FUNCTIONS(ENCLOSE_GL_LOAD)
#undef ENCLOSE_GL_LOAD
}

void GlApi::check(const char* what) const {
  const GLenum err = GetError();
  if (err != GL_NO_ERROR) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "0x%x", err);
    throw GlError(std::string("OpenGL error ") + buf + " in " + what);
  }
}

}  // namespace enclose::render
