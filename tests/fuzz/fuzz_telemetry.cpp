// Fuzz target: telemetry CSV files (io::parse_telemetry) and lookups in them.
#include <cstddef>
#include <cstdint>
#include <string>

#include "enclose/io/telemetry.hpp"
#include "fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  enclose::fuzz::expect_parsed_or_named_error("telemetry.csv", [&] {
    const enclose::io::Telemetry t = enclose::io::parse_telemetry(text, "telemetry.csv");
    const double t0 = t.samples.front().time, t1 = t.samples.back().time;
    for (double f : {-0.5, 0.0, 0.3, 0.5, 1.0, 1.5}) t.at(t0 + f * (t1 - t0));
  });
  return 0;
}
