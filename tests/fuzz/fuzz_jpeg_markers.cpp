// Fuzz target: the JPEG marker walker (io::is_lossy_jpeg), which reads a file's segment
// headers to tell the lossy DCT processes of T.81 from lossless ones before any decoder
// sees the bytes. It never throws: a walk past the buffer or a loop on a zero-length
// segment is the finding.
#include <cstddef>
#include <cstdint>

#include "enclose/io/image_files.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  enclose::io::is_lossy_jpeg(data, size);
  return 0;
}
