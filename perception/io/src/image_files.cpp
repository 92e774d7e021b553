#include "enclose/io/image_files.hpp"

#include <fstream>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "enclose/perception/image.hpp"

namespace enclose::io {

// The names this file takes from perception and config.
using perception::check_image;
using perception::ImageError;

cv::Mat read_image(const std::string& path, bool* lossy) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw ImageError(path + ": cannot open image file");
  const std::streamoff size = in.tellg();
  if (size <= 0) throw ImageError(path + ": image file is empty (0 bytes)");
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  in.seekg(0);
  if (!in.read(reinterpret_cast<char*>(bytes.data()), size)) throw ImageError(path + ": cannot read image file");
  cv::Mat image;
  try {
    image = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) { throw ImageError(path + ": cannot decode image: " + e.what()); }
  if (image.empty()) throw ImageError(path + ": cannot decode image (corrupt, truncated or not an image)");
  check_image(image, path);
  if (lossy) *lossy = is_lossy_jpeg(bytes.data(), bytes.size());
  return image;
}

bool is_lossy_jpeg(const std::uint8_t* data, std::size_t size) {
  // SOI, then marker segments FF xx, each but the standalone ones with a 2-byte big-endian
  // length that counts itself, up to the frame header (SOFn) that names the process.
  if (size < 4 || data[0] != 0xFF || data[1] != 0xD8) return false;
  std::size_t at = 2;
  while (at + 4 <= size) {
    if (data[at] != 0xFF) return false;
    const std::uint8_t marker = data[at + 1];
    if (marker == 0xFF) {  // a fill byte before the marker
      ++at;
      continue;
    }
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) {  // TEM, RSTn: no length
      at += 2;
      continue;
    }
    if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC)
      return marker != 0xC3 && marker != 0xC7 && marker != 0xCB && marker != 0xCF;
    if (marker == 0xDA || marker == 0xD9) return false;  // a scan or the end before any frame header
    const std::size_t length = (std::size_t(data[at + 2]) << 8) | data[at + 3];
    if (length < 2) return false;
    at += 2 + length;
  }
  return false;
}

}  // namespace enclose::io
