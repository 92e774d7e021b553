#pragma once
/// @file
/// The scalars configuration files may write as expressions.

#include <string>

namespace enclose::config {

/// Parses an angle or length scalar: a number, or an expression such as
/// "pi/9", "-2*pi/3", "11*pi/24", "7 deg". Throws std::invalid_argument.
double parse_scalar_expression(const std::string& text);

}  // namespace enclose::config
