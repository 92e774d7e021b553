#include "enclose/jobs/h264_writer.hpp"

#include "enclose/jobs/output_files.hpp"

#include <cmath>
#include <iostream>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include <opencv2/core.hpp>

namespace enclose::jobs {
namespace {

std::string av_error(int code) {
  char text[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(code, text, sizeof text);
  return text;
}

}  // namespace

struct H264Writer::Impl {
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  AVStream* stream = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  SwsContext* convert = nullptr;
  cv::Size size;      ///< what the caller writes
  cv::Size encoded;   ///< even, as 4:2:0 needs
  bool open = false;  ///< the header is written and the trailer is not

  ~Impl() {
    sws_freeContext(convert);
    av_packet_free(&packet);
    av_frame_free(&frame);
    avcodec_free_context(&codec);
    if (format) {
      if (format->pb) avio_closep(&format->pb);
      avformat_free_context(format);
    }
  }
};

H264Writer::H264Writer(const std::filesystem::path& path, double fps, cv::Size size, int threads)
    : impl_(std::make_unique<Impl>()), path_(path) {
  auto fail = [&](const std::string& what, int code) {
    throw OutputError(path.string() + ": " + what + (code < 0 ? " (" + av_error(code) + ")" : std::string()));
  };
  if (size.width <= 0 || size.height <= 0 || !(fps > 0) || !std::isfinite(fps))
    fail("cannot write a video of " + std::to_string(size.width) + "x" + std::to_string(size.height) + " at " +
             std::to_string(fps) + " fps",
         0);
  av_log_set_level(AV_LOG_ERROR);  // x264 reports its settings on every open otherwise
  Impl& m = *impl_;
  m.size = size;
  m.encoded = cv::Size(size.width + size.width % 2, size.height + size.height % 2);
  int rc = avformat_alloc_output_context2(&m.format, nullptr, "mp4", path.string().c_str());
  if (rc < 0 || !m.format) fail("cannot make an MP4 container", rc);

  const AVCodec* encoder = avcodec_find_encoder_by_name("libx264");
  if (!encoder) encoder = avcodec_find_encoder(AV_CODEC_ID_H264);
  codec_ = "h264";
  if (!encoder) {
    encoder = avcodec_find_encoder(AV_CODEC_ID_MPEG4);
    codec_ = "mpeg4";
    std::cerr << "enclose: warning: " << path.string()
              << ": FFmpeg has no H.264 encoder; writing MPEG-4 Part 2 instead (larger, and browsers do not play it)\n";
  }
  if (!encoder) fail("FFmpeg has neither an H.264 nor an MPEG-4 encoder", 0);
  m.codec = avcodec_alloc_context3(encoder);
  m.stream = avformat_new_stream(m.format, nullptr);
  if (!m.codec || !m.stream) fail("out of memory opening the encoder", 0);
  const AVRational rate = av_d2q(fps, 1 << 16);
  m.codec->width = m.encoded.width;
  m.codec->height = m.encoded.height;
  m.codec->pix_fmt = AV_PIX_FMT_YUV420P;
  m.codec->framerate = rate;
  m.codec->time_base = av_inv_q(rate);
  // A key frame (and so a fragment) every 2 s: what a cut-short file loses at most.
  m.codec->gop_size = std::max(1, static_cast<int>(std::lround(2 * fps)));
  m.codec->thread_count = std::max(1, threads);
  if (m.format->oformat->flags & AVFMT_GLOBALHEADER) m.codec->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  if (codec_ == "h264") {
    // veryfast with superfast's motion search and partitions, at CRF 23: 7.8 MB for the
    // main job's minute at 8.7 ms of CPU a 1440x480 frame, where x264's default (OpenCV's
    // choice) takes 25 ms for 6.6 MB, and superfast 6.9 ms for 11.6 MB (tools/README.md).
    av_opt_set(m.codec->priv_data, "preset", "veryfast", 0);
    av_opt_set(m.codec->priv_data, "crf", "23", 0);
    av_opt_set(m.codec->priv_data, "x264-params", "partitions=i8x8,i4x4:me=dia:subme=1", 0);
  } else {
    m.codec->flags |= AV_CODEC_FLAG_QSCALE;
    m.codec->global_quality = FF_QP2LAMBDA * 4;
  }
  rc = avcodec_open2(m.codec, encoder, nullptr);
  if (rc < 0) fail("cannot open the " + codec_ + " encoder", rc);
  rc = avcodec_parameters_from_context(m.stream->codecpar, m.codec);
  if (rc < 0) fail("cannot set the stream's parameters", rc);
  m.stream->time_base = m.codec->time_base;
  rc = avio_open(&m.format->pb, path.string().c_str(), AVIO_FLAG_WRITE);
  if (rc < 0) fail("cannot open for writing", rc);
  AVDictionary* options = nullptr;
  av_dict_set(&options, "movflags", "frag_keyframe+empty_moov+default_base_moof", 0);
  rc = avformat_write_header(m.format, &options);
  av_dict_free(&options);
  if (rc < 0) fail("cannot write the MP4 header", rc);
  m.open = true;
  m.frame = av_frame_alloc();
  m.packet = av_packet_alloc();
  if (!m.frame || !m.packet) fail("out of memory opening the encoder", 0);
  m.frame->format = m.codec->pix_fmt;
  m.frame->width = m.encoded.width;
  m.frame->height = m.encoded.height;
  rc = av_frame_get_buffer(m.frame, 0);
  if (rc < 0) fail("cannot allocate a frame", rc);
  m.convert = sws_getContext(m.encoded.width, m.encoded.height, AV_PIX_FMT_BGR24, m.encoded.width, m.encoded.height,
                             AV_PIX_FMT_YUV420P, SWS_BILINEAR, nullptr, nullptr, nullptr);
  if (!m.convert) fail("cannot convert BGR to YUV 4:2:0", 0);
}

H264Writer::~H264Writer() {
  try {
    close();
  } catch (const std::exception&) {  // NOLINT(bugprone-empty-catch): close() is how to see errors
  }
}

namespace {

/// Sends `frame` (nullptr: flush) and writes every packet the encoder has ready.
int encode(AVCodecContext* codec, AVFormatContext* format, AVStream* stream, AVPacket* packet, const AVFrame* frame) {
  int rc = avcodec_send_frame(codec, frame);
  if (rc < 0) return rc;
  for (;;) {
    rc = avcodec_receive_packet(codec, packet);
    if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return 0;
    if (rc < 0) return rc;
    if (packet->duration == 0) packet->duration = 1;  // one frame: a fragment's end needs it
    av_packet_rescale_ts(packet, codec->time_base, stream->time_base);
    packet->stream_index = stream->index;
    rc = av_interleaved_write_frame(format, packet);  // takes the packet's data
    if (rc < 0) return rc;
    if (format->pb->error < 0) return format->pb->error;
  }
}

}  // namespace

void H264Writer::write(const cv::Mat& bgr) {
  Impl& m = *impl_;
  if (!m.open) throw OutputError(path_.string() + ": the video is closed");
  if (bgr.type() != CV_8UC3 || bgr.size() != m.size)
    throw OutputError(path_.string() + ": a " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                      " frame of type " + std::to_string(bgr.type()) + " for a " + std::to_string(m.size.width) + "x" +
                      std::to_string(m.size.height) + " BGR video");
  cv::Mat source = bgr;
  if (m.encoded != m.size)
    cv::copyMakeBorder(bgr, source, 0, m.encoded.height - m.size.height, 0, m.encoded.width - m.size.width,
                       cv::BORDER_REPLICATE);
  int rc = av_frame_make_writable(m.frame);
  if (rc < 0) throw OutputError(path_.string() + ": cannot reuse the frame (" + av_error(rc) + ")");
  const std::uint8_t* planes[1] = {source.data};
  const int strides[1] = {static_cast<int>(source.step)};
  sws_scale(m.convert, planes, strides, 0, m.encoded.height, m.frame->data, m.frame->linesize);
  m.frame->pts = frames_;
  rc = encode(m.codec, m.format, m.stream, m.packet, m.frame);
  if (rc < 0)
    throw OutputError(path_.string() + ": writing frame " + std::to_string(frames_ + 1) + ": " + av_error(rc));
  ++frames_;
}

void H264Writer::close() {
  Impl& m = *impl_;
  if (!m.open) return;
  m.open = false;
  int rc = encode(m.codec, m.format, m.stream, m.packet, nullptr);
  const int trailer = av_write_trailer(m.format);
  if (rc >= 0) rc = trailer;
  const int closed = avio_closep(&m.format->pb);
  if (rc >= 0) rc = closed;
  if (rc < 0) throw OutputError(path_.string() + ": finishing the video: " + av_error(rc));
}

}  // namespace enclose::jobs
