// Video files with FFmpeg's libraries: RGB frames converted to YUV 4:2:0 (libswscale),
// encoded (libavcodec: libx264, else MPEG-4 part 2) on a thread of their own and muxed
// (libavformat) into a temporary file that Finish renames onto the video's path.
#include "roar/exec/video.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <mutex>
#include <random>
#include <thread>

#include "absl/strings/str_cat.h"

namespace roar::exec {
namespace {

namespace fs = std::filesystem;

// Frames queued for the encoder at most; Add blocks beyond.
constexpr size_t kQueuedFrames = 8;

std::string AvError(int code) {
  char text[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, text, sizeof text);
  return text;
}

// A hidden name beside `path` for the file being written.
fs::path TempPath(const fs::path& path) {
  std::random_device rd;
  return path.parent_path() /
         absl::StrCat(".", path.filename().string(), ".part-", ::getpid(), "-", rd() % 100000);
}

}  // namespace

struct VideoWriter::Impl {
  fs::path path, temp;
  VideoOptions options;
  std::string codec_name;
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  AVStream* stream = nullptr;
  SwsContext* sws = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  bool io_open = false, finished = false;
  int64_t added = 0, next_pts = 0;

  std::mutex mu;
  std::condition_variable changed;
  std::deque<Image> queue;
  bool closing = false;
  absl::Status error;  // the encoder thread's first error
  double encode_seconds = 0;
  std::thread worker;

  ~Impl() {
    StopWorker();
    if (codec != nullptr) avcodec_free_context(&codec);
    if (io_open) avio_closep(&format->pb);
    if (format != nullptr) avformat_free_context(format);
    if (sws != nullptr) sws_freeContext(sws);
    if (frame != nullptr) av_frame_free(&frame);
    if (packet != nullptr) av_packet_free(&packet);
    if (!finished && !temp.empty()) {
      std::error_code ec;
      fs::remove(temp, ec);
    }
  }

  absl::Status Fail(const char* what, int code) {
    return absl::InternalError(
        absl::StrCat("video '", path.string(), "': ", what, ": ", AvError(code)));
  }

  // Sends a frame (nullptr: the end) and writes the packets the encoder returns.
  absl::Status Send(AVFrame* f) {
    if (int rc = avcodec_send_frame(codec, f); rc < 0) return Fail("encoding", rc);
    while (true) {
      int rc = avcodec_receive_packet(codec, packet);
      if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return absl::OkStatus();
      if (rc < 0) return Fail("encoding", rc);
      av_packet_rescale_ts(packet, codec->time_base, stream->time_base);
      packet->stream_index = stream->index;
      rc = av_interleaved_write_frame(format, packet);  // takes the packet's data
      if (rc < 0) return Fail("writing", rc);
    }
  }

  absl::Status Encode(const Image& image) {
    sws = sws_getCachedContext(sws, image.width, image.height, AV_PIX_FMT_RGB24, codec->width,
                               codec->height, AV_PIX_FMT_YUV420P, SWS_BILINEAR, nullptr, nullptr,
                               nullptr);
    if (sws == nullptr) return absl::InternalError("video: no scaler for this frame size");
    if (int rc = av_frame_make_writable(frame); rc < 0) return Fail("frame", rc);
    const uint8_t* src[1] = {image.rgb.data()};
    const int stride[1] = {image.width * 3};
    sws_scale(sws, src, stride, 0, image.height, frame->data, frame->linesize);
    frame->pts = next_pts++;
    return Send(frame);
  }

  void Run() {
    std::unique_lock lock(mu);
    while (true) {
      changed.wait(lock, [&] { return closing || !queue.empty(); });
      if (queue.empty()) return;  // closing
      Image image = std::move(queue.front());
      queue.pop_front();
      lock.unlock();
      auto start = std::chrono::steady_clock::now();
      absl::Status s = error.ok() ? Encode(image) : absl::OkStatus();
      double spent =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      lock.lock();
      encode_seconds += spent;
      if (error.ok()) error = s;
      changed.notify_all();
    }
  }

  void StopWorker() {
    if (!worker.joinable()) return;
    {
      std::lock_guard lock(mu);
      closing = true;
    }
    changed.notify_all();
    worker.join();
  }
};

VideoWriter::VideoWriter() : impl_(std::make_unique<Impl>()) {}
VideoWriter::~VideoWriter() = default;

absl::StatusOr<std::unique_ptr<VideoWriter>> VideoWriter::Open(const std::string& path,
                                                               const VideoOptions& options) {
  if (options.fps < 1 || options.fps > 240) {
    return absl::InvalidArgumentError(
        absl::StrCat("video frame rate ", options.fps, " is not in 1..240"));
  }
  if (options.width < 16 || options.height < 16 || options.width > 7680 || options.height > 4320) {
    return absl::InvalidArgumentError(absl::StrCat("video size ", options.width, "x",
                                                   options.height, " is not in 16x16..7680x4320"));
  }
  if (options.crf < 0 || options.crf > 51) {
    return absl::InvalidArgumentError(absl::StrCat("video crf ", options.crf, " is not in 0..51"));
  }
  // The encoder's messages are not the program's output; errors come back as statuses.
  av_log_set_level(AV_LOG_ERROR);
  std::unique_ptr<VideoWriter> w(new VideoWriter());
  Impl& v = *w->impl_;
  v.options = options;
  v.options.width &= ~1;
  v.options.height &= ~1;
  v.path = fs::absolute(path);
  const AVOutputFormat* container = av_guess_format(nullptr, v.path.c_str(), nullptr);
  if (path.empty() || container == nullptr || v.path.filename().empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("video '", path, "': cannot tell the container from the name (use .mp4)"));
  }
  std::error_code ec;
  if (fs::is_directory(v.path, ec)) {
    return absl::FailedPreconditionError(absl::StrCat("video '", path, "' is a directory"));
  }
  v.temp = TempPath(v.path);
  if (int rc = avformat_alloc_output_context2(&v.format, container, nullptr, v.temp.c_str());
      rc < 0) {
    return v.Fail("container", rc);
  }
  const AVCodec* encoder = avcodec_find_encoder_by_name("libx264");
  if (encoder == nullptr) encoder = avcodec_find_encoder(AV_CODEC_ID_MPEG4);
  if (encoder == nullptr)
    return absl::InternalError("video: FFmpeg has no H.264 or MPEG-4 encoder");
  v.codec_name = encoder->name;
  v.codec = avcodec_alloc_context3(encoder);
  v.codec->width = v.options.width;
  v.codec->height = v.options.height;
  v.codec->time_base = AVRational{1, v.options.fps};
  v.codec->framerate = AVRational{v.options.fps, 1};
  v.codec->pix_fmt = AV_PIX_FMT_YUV420P;
  v.codec->gop_size = 2 * v.options.fps;  // a key frame every 2 s: seeking stays quick
  v.codec->thread_count = 0;              // as many as the encoder likes
  if (v.codec_name == "libx264") {
    if (av_opt_set(v.codec->priv_data, "preset", v.options.preset.c_str(), 0) < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("video: '", v.options.preset, "' is not an x264 preset"));
    }
    av_opt_set(v.codec->priv_data, "crf", std::to_string(v.options.crf).c_str(), 0);
  } else {
    v.codec->bit_rate = 4'000'000;
  }
  if (container->flags & AVFMT_GLOBALHEADER) v.codec->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  if (int rc = avcodec_open2(v.codec, encoder, nullptr); rc < 0) return v.Fail("encoder", rc);
  v.stream = avformat_new_stream(v.format, nullptr);
  if (v.stream == nullptr) return absl::InternalError("video: cannot add a stream");
  v.stream->time_base = v.codec->time_base;
  v.stream->avg_frame_rate = v.codec->framerate;
  if (int rc = avcodec_parameters_from_context(v.stream->codecpar, v.codec); rc < 0) {
    return v.Fail("stream", rc);
  }
  if (int rc = avio_open(&v.format->pb, v.temp.c_str(), AVIO_FLAG_WRITE); rc < 0) {
    return absl::FailedPreconditionError(absl::StrCat(
        "cannot write video '", path, "' (in ", v.path.parent_path().string(), "): ", AvError(rc)));
  }
  v.io_open = true;
  AVDictionary* muxer = nullptr;
  // The index first, so that players can start before the whole file has arrived.
  if (std::string_view(container->name).find("mp4") != std::string_view::npos) {
    av_dict_set(&muxer, "movflags", "+faststart", 0);
  }
  int rc = avformat_write_header(v.format, &muxer);
  av_dict_free(&muxer);
  if (rc < 0) return v.Fail("header", rc);
  v.frame = av_frame_alloc();
  v.packet = av_packet_alloc();
  v.frame->format = AV_PIX_FMT_YUV420P;
  v.frame->width = v.options.width;
  v.frame->height = v.options.height;
  if (int r = av_frame_get_buffer(v.frame, 0); r < 0) return v.Fail("frame", r);
  v.worker = std::thread([&v] { v.Run(); });
  return w;
}

absl::Status VideoWriter::Add(const Image& frame) {
  Impl& v = *impl_;
  if (v.finished || !v.worker.joinable()) {
    return absl::FailedPreconditionError("video: frame added after Finish");
  }
  if (frame.width <= 0 || frame.height <= 0 ||
      frame.rgb.size() != static_cast<size_t>(frame.width) * frame.height * 3) {
    return absl::InvalidArgumentError("video: a frame that is not an RGB image");
  }
  std::unique_lock lock(v.mu);
  v.changed.wait(lock, [&] { return v.queue.size() < kQueuedFrames || !v.error.ok(); });
  if (!v.error.ok()) return v.error;
  v.queue.push_back(frame);
  ++v.added;
  v.changed.notify_all();
  return absl::OkStatus();
}

absl::Status VideoWriter::Finish() {
  Impl& v = *impl_;
  if (v.finished) return absl::OkStatus();
  v.StopWorker();
  if (!v.error.ok()) return v.error;
  if (v.added == 0) {
    return absl::FailedPreconditionError(absl::StrCat("video '", v.path.string(), "': no frames"));
  }
  if (absl::Status s = v.Send(nullptr); !s.ok()) return s;
  if (int rc = av_write_trailer(v.format); rc < 0) return v.Fail("trailer", rc);
  v.io_open = false;
  if (int rc = avio_closep(&v.format->pb); rc < 0) return v.Fail("closing", rc);
  std::error_code ec;
  fs::rename(v.temp, v.path, ec);
  if (ec) {
    return absl::FailedPreconditionError(
        absl::StrCat("cannot write video '", v.path.string(), "': ", ec.message()));
  }
  v.finished = true;
  return absl::OkStatus();
}

int64_t VideoWriter::frames() const { return impl_->added; }
int VideoWriter::width() const { return impl_->options.width; }
int VideoWriter::height() const { return impl_->options.height; }
int VideoWriter::fps() const { return impl_->options.fps; }
const std::string& VideoWriter::codec() const { return impl_->codec_name; }
double VideoWriter::encode_seconds() const {
  std::lock_guard lock(impl_->mu);
  return impl_->encode_seconds;
}

}  // namespace roar::exec
