#include "enclose/io/telemetry.hpp"
#include "enclose/perception/angles.hpp"

#include "enclose/config/input_checks.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

namespace enclose::io {

// The names this file takes from perception and config.
using config::parse_finite_number;
using perception::wrap_pi;

namespace {

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r"), e = cell.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

[[noreturn]] void throw_at(const std::string& name, int line, const std::string& column, const std::string& rule) {
  throw std::runtime_error(name + ":" + std::to_string(line) + ": " + column + ": " + rule);
}

}  // namespace

double interpolate_angle(double a, double b, double f) { return a + f * wrap_pi(b - a); }

TelemetrySample Telemetry::at(double time, bool* inside) const {
  if (samples.empty()) {
    if (inside) *inside = false;
    return {};
  }
  if (inside) *inside = time >= samples.front().time && time <= samples.back().time;
  if (time <= samples.front().time) return samples.front();
  if (time >= samples.back().time) return samples.back();
  const auto hi = std::upper_bound(samples.begin(), samples.end(), time,
                                   [](double t, const TelemetrySample& s) { return t < s.time; });
  const TelemetrySample& b = *hi;
  const TelemetrySample& a = *(hi - 1);
  const double f = (time - a.time) / (b.time - a.time);
  TelemetrySample s;
  s.time = time;
  s.pan = interpolate_angle(a.pan, b.pan, f);
  s.tilt = a.tilt + f * (b.tilt - a.tilt);
  s.heading = interpolate_angle(a.heading, b.heading, f);
  s.x = a.x + f * (b.x - a.x);
  s.y = a.y + f * (b.y - a.y);
  return s;
}

Telemetry parse_telemetry(const std::string& text, const std::string& name) {
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  auto fail = [&](const std::string& column, const std::string& rule) { throw_at(name, line_no, column, rule); };
  std::map<std::string, int> col;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") != std::string::npos) break;
  }
  if (line.find_first_not_of(" \t\r") == std::string::npos)
    throw std::runtime_error(name + ": the file is empty (no header)");
  const std::vector<std::string> header = split_csv(line);
  for (std::size_t k = 0; k < header.size(); ++k) col[header[k]] = static_cast<int>(k);
  for (const char* required : {"time", "pan", "heading"})
    if (!col.count(required))
      fail(required, "missing column (the header needs time, pan, heading; optional tilt, x, y)");
  Telemetry tel;
  tel.has_position = col.count("x") && col.count("y");
  if (col.count("x") != col.count("y")) fail(col.count("x") ? "y" : "x", "missing column (x and y come together)");
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::vector<std::string> cells = split_csv(line);
    auto value = [&](const char* column) {
      const int k = col.at(column);
      if (k >= static_cast<int>(cells.size())) throw_at(name, line_no, column, "missing value");
      const std::optional<double> v = parse_finite_number(cells[k]);
      if (!v) throw_at(name, line_no, column, "'" + cells[k] + "' is not a finite number");
      return *v;
    };
    TelemetrySample s;
    s.time = value("time");
    s.pan = value("pan");
    s.heading = value("heading");
    if (col.count("tilt")) s.tilt = value("tilt");
    if (tel.has_position) {
      s.x = value("x");
      s.y = value("y");
    }
    if (!tel.samples.empty() && !(s.time > tel.samples.back().time)) {
      std::ostringstream os;
      os << "time = " << s.time << " after " << tel.samples.back().time << ": must increase";
      fail("time", os.str());
    }
    tel.samples.push_back(s);
  }
  if (tel.samples.empty()) fail("time", "no samples after the header");
  return tel;
}

Telemetry load_telemetry(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the telemetry file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_telemetry(ss.str(), path);
}

}  // namespace enclose::io
