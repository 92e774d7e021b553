// Fuzz target: image-set specs (sim::parse_image_set_spec) and the first images they
// expand to (the random layout of each, without rendering).
#include <cstddef>
#include <cstdint>
#include <string>

#include "enclose/sim/image_set.hpp"
#include "fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  enclose::fuzz::expect_parsed_or_named_error("spec.yaml", [&] {
    const enclose::sim::ImageSetSpec spec = enclose::sim::parse_image_set_spec(text, "spec.yaml");
    enclose::sim::image_set_size(spec);
    enclose::sim::for_each_image_item(spec, 3, [](std::size_t, const enclose::sim::ImageItem&) { return true; });
  });
  return 0;
}
