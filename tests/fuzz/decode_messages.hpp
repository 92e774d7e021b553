#pragma once
// The decoders of every message type a camera bag carries, run on one message's bytes:
// shared by the MCAP and ROS 1 bag targets. A message that does not decode must be a
// RosMessageError; nothing may crash or read past the buffer.
#include <cstddef>
#include <cstdint>

#include "enclose/io/ros_messages.hpp"

namespace enclose::fuzz {

inline void decode_messages(const std::uint8_t* data, std::size_t size, io::Serialization s) {
  using namespace enclose::io;
  try {
    image_to_mat(decode_image(data, size, s));
  } catch (const RosMessageError&) {}
  try {
    compressed_to_mat(decode_compressed_image(data, size, s));
  } catch (const RosMessageError&) {}
  try {
    camera_model_of(decode_camera_info(data, size, s));
  } catch (const RosMessageError&) {}
  try {
    decode_odometry(data, size, s);
  } catch (const RosMessageError&) {}
  try {
    decode_tf_message(data, size, s);
  } catch (const RosMessageError&) {}
}

}  // namespace enclose::fuzz
