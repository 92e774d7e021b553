// Fuzz target: MCAP files (io::McapReader, the data section and the summary) and
// the CDR (and ROS 1) decoders of every message type a camera bag carries, on whatever the file's
// messages hold. A bag error must be one line naming the file; a message that does not
// decode is a RosMessageError (the replay adds the file and topic); nothing may crash or
// read past a buffer.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "enclose/io/mcap.hpp"
#include "enclose/io/ros_messages.hpp"
#include "decode_messages.hpp"
#include "fuzz_check.hpp"

namespace {

void decode_all(const std::uint8_t* data, std::size_t size) {
  enclose::fuzz::decode_messages(data, size, enclose::io::Serialization::cdr);
  enclose::fuzz::decode_messages(data, size, enclose::io::Serialization::ros1);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // McapReader reads files: the input goes to one of this process's own.
  static const std::string path = "/tmp/enclose_fuzz_bag_" + std::to_string(getpid()) + ".mcap";
  enclose::fuzz::write_input(path, data, size);
  enclose::fuzz::expect_parsed_or_named_error(path.c_str(), [&] {
    enclose::io::McapReader reader(path);
    reader.summary();
    enclose::io::McapMessage m;
    while (reader.next(m)) decode_all(m.data, m.size);
  });
  decode_all(data, size);  // the raw input as a message, too
  return 0;
}
