// Fuzz target: a rosbag2 folder's metadata.yaml (io::BagReader on the folder, and every
// message of the storage files it names). The folder holds the input as metadata.yaml
// beside two valid storage files of the other targets' seeds (tiny_none.mcap, tiny.db3),
// so an input that names them is read on through their messages. A bag error must be one
// line naming the folder.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "enclose/io/bag.hpp"
#include "fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace fs = std::filesystem;
  static const fs::path folder = [] {
    const fs::path dir = fs::temp_directory_path() / ("enclose_fuzz_rosbag2_" + std::to_string(getpid()));
    fs::create_directories(dir);
    const fs::path seeds = fs::path(ENCLOSE_SOURCE_DIR) / "tests" / "fuzz" / "seeds";
    fs::copy_file(seeds / "bag" / "tiny_none.mcap", dir / "tiny_none.mcap", fs::copy_options::overwrite_existing);
    fs::copy_file(seeds / "db3" / "tiny.db3", dir / "tiny.db3", fs::copy_options::overwrite_existing);
    return dir;
  }();
  enclose::fuzz::write_input((folder / "metadata.yaml").string(), data, size);
  enclose::fuzz::expect_parsed_or_named_error(folder.c_str(), [&] {
    enclose::io::BagReader reader(folder.string());
    enclose::io::BagMessage m;
    while (reader.next(m)) {}
  });
  return 0;
}
