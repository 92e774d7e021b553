// Fuzz target: MCAP files (io::McapReader, the data section and the summary) and
// the CDR decoders of every message type a camera bag carries, on whatever the file's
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
#include "fuzz_check.hpp"

namespace {

void decode_all(const std::uint8_t* data, std::size_t size) {
  using namespace enclose::perception;
  using namespace enclose::io;
  try {
    image_to_mat(decode_image(data, size));
  } catch (const RosMessageError&) {}
  try {
    compressed_to_mat(decode_compressed_image(data, size));
  } catch (const RosMessageError&) {}
  try {
    camera_model_of(decode_camera_info(data, size));
  } catch (const RosMessageError&) {}
  try {
    decode_odometry(data, size);
  } catch (const RosMessageError&) {}
  try {
    decode_tf_message(data, size);
  } catch (const RosMessageError&) {}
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
