#include "enclose/config/scalar_expression.hpp"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

namespace enclose::config {

double parse_scalar_expression(const std::string& text) {
  std::string s;
  for (char c : text)
    if (!std::isspace(static_cast<unsigned char>(c))) s += c;
  if (s.empty()) throw std::invalid_argument("empty");
  double scale = 1.0;
  auto ends_with = [&](const std::string& suf) {
    return s.size() >= suf.size() && s.compare(s.size() - suf.size(), suf.size(), suf) == 0;
  };
  if (ends_with("deg")) {
    scale = M_PI / 180.0;
    s.resize(s.size() - 3);
  }
  double sign = 1.0;
  std::size_t pos = 0;
  if (pos < s.size() && (s[pos] == '-' || s[pos] == '+')) {
    if (s[pos] == '-') sign = -1.0;
    ++pos;
  }
  // factor (('*' | '/') factor)*, factor = number | "pi"
  double value = 1.0;
  char op = '*';
  bool any = false;
  while (pos <= s.size()) {
    double f;
    if (s.compare(pos, 2, "pi") == 0) {
      f = M_PI;
      pos += 2;
    } else {
      const char* begin = s.c_str() + pos;
      char* end = nullptr;
      f = std::strtod(begin, &end);
      if (end == begin) throw std::invalid_argument("not a number");
      pos += static_cast<std::size_t>(end - begin);
    }
    value = op == '*' ? value * f : value / f;
    any = true;
    if (pos == s.size()) break;
    if (s[pos] != '*' && s[pos] != '/') throw std::invalid_argument("unexpected character");
    op = s[pos++];
  }
  if (!any) throw std::invalid_argument("empty");
  return sign * value * scale;
}

}  // namespace enclose::config
