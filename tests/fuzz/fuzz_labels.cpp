// Fuzz target: image-set labels files (sim::parse_image_set_labels), the format other
// renderers write for edge-bench.
#include <cstddef>
#include <cstdint>
#include <string>

#include "enclose/sim/image_set_reader.hpp"
#include "fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  enclose::fuzz::expect_parsed_or_named_error(
      "labels.jsonl", [&] { enclose::sim::parse_image_set_labels(text, "labels.jsonl", "/nonexistent"); });
  return 0;
}
