#include "enclose/render/renderer_options.hpp"

#include <stdexcept>

namespace enclose::render {

const char* backend_name(Backend b) { return b == Backend::osmesa ? "osmesa" : "egl"; }

Backend parse_backend(const std::string& name) {
  if (name == "osmesa") return Backend::osmesa;
  if (name == "egl") return Backend::egl;
  throw std::invalid_argument("backend = '" + name + "': must be osmesa or egl");
}

const char* antialiasing_name(Antialiasing a) {
  switch (a) {
    case Antialiasing::none:
      return "none";
    case Antialiasing::analytic:
      return "analytic";
    case Antialiasing::msaa4:
      return "msaa4";
  }
  return "?";
}

Antialiasing parse_antialiasing(const std::string& name) {
  if (name == "none") return Antialiasing::none;
  if (name == "analytic") return Antialiasing::analytic;
  if (name == "msaa4") return Antialiasing::msaa4;
  throw std::invalid_argument("antialiasing = '" + name + "': must be none, analytic or msaa4");
}

}  // namespace enclose::render
