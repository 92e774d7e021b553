#include "enclose/perception/image_io.hpp"

#include <fstream>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace enclose::perception {
namespace {

const char* depth_name(int depth) {
  switch (depth) {
    case CV_8U:
      return "8-bit unsigned";
    case CV_8S:
      return "8-bit signed";
    case CV_16U:
      return "16-bit unsigned";
    case CV_16S:
      return "16-bit signed";
    case CV_32S:
      return "32-bit integer";
    case CV_32F:
      return "32-bit float";
    case CV_64F:
      return "64-bit float";
    default:
      return "unknown";
  }
}

void check_image(const cv::Mat& image, const std::string& what) {
  if (image.empty()) throw ImageError(what + ": image is empty: must have at least one pixel");
  if (image.depth() != CV_8U)
    throw ImageError(what + ": depth = " + depth_name(image.depth()) + ": must be 8-bit unsigned");
  const int c = image.channels();
  if (c != 1 && c != 3 && c != 4)
    throw ImageError(what + ": channels = " + std::to_string(c) + ": must be 1 (grey), 3 (BGR) or 4 (BGRA)");
}

}  // namespace

cv::Mat as_gray8(const cv::Mat& image, const std::string& what) {
  check_image(image, what);
  if (image.channels() == 1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, image.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
  return gray;
}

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

}  // namespace enclose::perception
