#include "chunk_compression.hpp"

#include <bzlib.h>
#include <lz4frame.h>
// ZSTD_decompressBound (exported by Debian's libzstd; "static" only in its API promise).
#define ZSTD_STATIC_LINKING_ONLY
#include <zstd.h>

#include <algorithm>
#include <memory>

namespace enclose::io::detail {

std::string check_declared_size(const std::string& compression, const std::uint8_t* compressed, std::size_t size,
                                std::uint64_t declared) {
  std::uint64_t bound = 0;
  if (compression == "zstd") {
    // Exact where every frame states its content size, else zstd's own upper bound.
    const unsigned long long b = ZSTD_decompressBound(compressed, size);
    if (b == ZSTD_CONTENTSIZE_ERROR) return "zstd chunk: its records are not zstd frames";
    bound = b;
  } else if (compression == "lz4") {
    // An LZ4 sequence's match grows by at most 255 bytes per input byte; each block
    // (at most 4 MiB) may also be stored raw, so this bound holds for any frame.
    bound = 255ull * size + (4ull << 20);
  } else if (compression == "bz2") {
    // A bzip2 stream of one repeated byte reaches about 1.4 million to one (its two
    // run-length stages); 2^24 to one bounds any stream with room to spare. The bound
    // only refuses absurd claims early: the output grows with what is really there.
    bound = (std::uint64_t(size) + 1) << 24;
  } else {
    return "compression '" + compression + "' is not zstd, lz4 or bz2";
  }
  if (declared > bound)
    return compression + " chunk declares " + std::to_string(declared) + " bytes uncompressed; its " +
           std::to_string(size) + " bytes of frames hold at most " + std::to_string(bound);
  return "";
}

std::string decompress(const std::string& compression, const std::uint8_t* in, std::size_t size, std::size_t declared,
                       ByteBuffer& out) {
  // The output grows as the decompressor fills it (from 1 MiB, doubling, up to one byte
  // past the declared size, which tells a chunk that holds more than it says): a frame's
  // own header can claim any size, so memory follows what is really there.
  std::size_t produced = 0;
  out.clear();
  std::string error;
  auto make_room = [&] {
    if (produced < out.size()) return true;
    if (out.size() > declared) {
      error = compression + " chunk holds more than the " + std::to_string(declared) + " bytes it declares";
      return false;
    }
    out.resize(std::min(declared + 1, std::max<std::size_t>(2 * out.size(), std::size_t(1) << 20)));
    return true;
  };
  bool ended = false;  // the (last) frame or stream ended
  if (compression == "zstd") {
    const std::unique_ptr<ZSTD_DStream, std::size_t (*)(ZSTD_DStream*)> stream(ZSTD_createDStream(), ZSTD_freeDStream);
    if (!stream || ZSTD_isError(ZSTD_initDStream(stream.get()))) return "zstd: no decompression context";
    ZSTD_inBuffer input{in, size, 0};
    for (;;) {
      if (!make_room()) return error;
      ZSTD_outBuffer output{out.data(), out.size(), produced};
      const std::size_t rc = ZSTD_decompressStream(stream.get(), &output, &input);
      if (ZSTD_isError(rc)) return std::string("zstd chunk does not decompress (") + ZSTD_getErrorName(rc) + ")";
      produced = output.pos;
      ended = rc == 0;
      if (input.pos == input.size && (rc == 0 || output.pos < output.size)) break;  // all read, all flushed
    }
  } else if (compression == "lz4") {
    LZ4F_dctx* raw = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&raw, LZ4F_VERSION))) return "lz4: no context";
    const std::unique_ptr<LZ4F_dctx, LZ4F_errorCode_t (*)(LZ4F_dctx*)> dctx(raw, LZ4F_freeDecompressionContext);
    std::size_t in_at = 0;
    for (;;) {
      if (!make_room()) return error;
      std::size_t in_n = size - in_at, out_n = out.size() - produced;
      const std::size_t rc = LZ4F_decompress(dctx.get(), out.data() + produced, &out_n, in + in_at, &in_n, nullptr);
      if (LZ4F_isError(rc)) return std::string("lz4 chunk does not decompress (") + LZ4F_getErrorName(rc) + ")";
      in_at += in_n;
      produced += out_n;
      ended = rc == 0;
      if (rc == 0) break;                                           // the frame ended
      if (in_at == size && produced < out.size()) break;            // all read: cut short
      if (in_n == 0 && out_n == 0 && produced < out.size()) break;  // no progress
    }
  } else if (compression == "bz2") {
    bz_stream s{};
    if (BZ2_bzDecompressInit(&s, 0, 0) != BZ_OK) return "bz2: no decompression context";
    const std::unique_ptr<bz_stream, int (*)(bz_stream*)> stream(&s, BZ2_bzDecompressEnd);
    s.next_in = const_cast<char*>(reinterpret_cast<const char*>(in));  // bzlib's API is not const
    s.avail_in = static_cast<unsigned>(std::min<std::size_t>(size, 0xffffffffu));
    for (;;) {
      if (!make_room()) return error;
      s.next_out = reinterpret_cast<char*>(out.data() + produced);
      s.avail_out = static_cast<unsigned>(std::min<std::size_t>(out.size() - produced, 0xffffffffu));
      const unsigned before = s.avail_out;
      const int rc = BZ2_bzDecompress(&s);
      produced += before - s.avail_out;
      if (rc == BZ_STREAM_END) {
        ended = true;
        break;
      }
      if (rc != BZ_OK) return "bz2 chunk does not decompress (bzlib error " + std::to_string(rc) + ")";
      if (s.avail_in == 0 && s.avail_out > 0) break;  // all read, stream unfinished: cut short
    }
  } else {
    return "compression '" + compression + "' is not zstd, lz4 or bz2";
  }
  if (!ended)
    return compression + " chunk decompresses to " + std::to_string(produced) + " bytes, not the " +
           std::to_string(declared) + " it declares (frame incomplete)";
  if (produced != declared)
    return compression + " chunk decompresses to " + std::to_string(produced) + " bytes, not the " +
           std::to_string(declared) + " it declares";
  out.resize(produced);
  return "";
}

}  // namespace enclose::io::detail
