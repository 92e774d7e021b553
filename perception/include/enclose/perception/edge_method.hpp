#pragma once
/// @file
/// Which edge locator perception runs (edges.hpp describes each). A header of its own, with
/// no OpenCV, because scenario files name it and the simulation core reads them.

#include <stdexcept>
#include <string>

namespace enclose::perception {

enum class EdgeMethod { canny, gradient, area, model };

inline const char* to_string(EdgeMethod method) {
  switch (method) {
    case EdgeMethod::canny:
      return "canny";
    case EdgeMethod::gradient:
      return "gradient";
    case EdgeMethod::area:
      return "area";
    case EdgeMethod::model:
      return "model";
  }
  return "?";
}

/// Throws std::invalid_argument naming the value and the choices.
inline EdgeMethod parse_edge_method(const std::string& name) {
  if (name == "canny") return EdgeMethod::canny;
  if (name == "gradient") return EdgeMethod::gradient;
  if (name == "area") return EdgeMethod::area;
  if (name == "model") return EdgeMethod::model;
  throw std::invalid_argument("edge method = '" + name + "': must be canny, gradient, area or model");
}

}  // namespace enclose::perception
