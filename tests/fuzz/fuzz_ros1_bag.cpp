// Fuzz target: ROS 1 bags (io::Ros1BagReader: the bag header, chunks none / bz2 / lz4,
// connection and message records, the index section) and the ROS 1 decoders of every
// message type a camera bag carries, on whatever the bag's messages hold. A bag error must
// be one line naming the file; nothing may crash, read past a buffer or allocate what a
// few corrupt bytes claim.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "decode_messages.hpp"
#include "enclose/io/ros1_bag.hpp"
#include "fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // Ros1BagReader reads files: the input goes to one of this process's own.
  static const std::string path = "/tmp/enclose_fuzz_ros1_bag_" + std::to_string(getpid()) + ".bag";
  enclose::fuzz::write_input(path, data, size);
  enclose::fuzz::expect_parsed_or_named_error(path.c_str(), [&] {
    enclose::io::Ros1BagReader reader(path);
    reader.index();
    enclose::io::Ros1Message m;
    while (reader.next(m)) enclose::fuzz::decode_messages(m.data, m.size, enclose::io::Serialization::ros1);
  });
  return 0;
}
