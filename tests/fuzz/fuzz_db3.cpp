// Fuzz target: rosbag2's sqlite3 storage (io::BagReader on a .db3 file: its topics and
// messages tables, read through sqlite3). The input is the file. A bag error must be one
// line naming the file; nothing may crash, however the tables' types, rows or the file
// itself are damaged.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include "enclose/io/bag.hpp"
#include "fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/tmp/enclose_fuzz_db3_" + std::to_string(getpid()) + ".db3";
  enclose::fuzz::write_input(path, data, size);
  enclose::fuzz::expect_parsed_or_named_error(path.c_str(), [&] {
    enclose::io::BagReader reader(path);
    enclose::io::BagMessage m;
    while (reader.next(m)) {}
  });
  return 0;
}
