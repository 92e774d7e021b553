#pragma once
// The chunk compressions the bag formats use (MCAP: zstd, lz4; ROS 1: bz2, lz4), one
// decompressor with one defence for both readers: a chunk's declared size is checked
// against what its compressed bytes can hold before anything is allocated, and the output
// grows only as the decompressor fills it, so a few corrupt bytes cannot claim gigabytes.
#include <cstdint>
#include <string>
#include <vector>

#include "enclose/io/byte_buffer.hpp"

namespace enclose::io::detail {

/// "" when `compressed` bytes of `compression` ("zstd", "lz4" frame format, "bz2") may
/// hold `declared` bytes; else why not, in words.
std::string check_declared_size(const std::string& compression, const std::uint8_t* compressed, std::size_t size,
                                std::uint64_t declared);

/// Decompresses into `out`, which then holds exactly `declared` bytes; "" on success, else
/// what went wrong ("lz4 chunk does not decompress (ERROR_...)", "... decompresses to N
/// bytes, not the M it declares"). Call check_declared_size first.
std::string decompress(const std::string& compression, const std::uint8_t* compressed, std::size_t size,
                       std::size_t declared, ByteBuffer& out);

}  // namespace enclose::io::detail
