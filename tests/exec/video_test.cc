// Tests of robot/exec/src/video.cc and bitmap_font.cc: captions drawn on frames, videos written
// whole (read back with FFmpeg: frame count, rate, colours) or not at all, and `roar-robot exec
// --video`.
#include "roar/exec/video.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libswscale/swscale.h>
}

#include <filesystem>
#include <fstream>

#include "roar_testing_core.h"

namespace roar::exec {
namespace {

namespace fs = std::filesystem;

Image Solid(int w, int h, uint8_t r, uint8_t g, uint8_t b) {
  Image image{w, h, std::vector<uint8_t>(static_cast<size_t>(w) * h * 3)};
  for (size_t i = 0; i < image.rgb.size(); i += 3) {
    image.rgb[i] = r;
    image.rgb[i + 1] = g;
    image.rgb[i + 2] = b;
  }
  return image;
}

const uint8_t* Pixel(const Image& image, int x, int y) {
  return image.rgb.data() + (static_cast<size_t>(y) * image.width + x) * 3;
}

int Inked(const Image& image, int x0, int y0, int x1, int y1) {
  int n = 0;
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) n += Pixel(image, x, y)[0] == 255;
  }
  return n;
}

TEST(BitmapFont, DrawsGlyphsWhereTheTextGoesAndNowhereElse) {
  static constexpr uint8_t kWhite[3] = {255, 255, 255};
  Image image = Solid(80, 20, 0, 0, 0);
  EXPECT_EQ(TextWidth("AB", 2), 22);
  EXPECT_EQ(TextWidth("", 2), 0);
  DrawText(image, 4, 3, "H1", 2, kWhite);
  EXPECT_GT(Inked(image, 4, 3, 14, 17), 20) << "the H";
  EXPECT_GT(Inked(image, 16, 3, 26, 17), 10) << "the 1";
  EXPECT_EQ(Inked(image, 0, 0, 80, 3), 0) << "above the text";
  EXPECT_EQ(Inked(image, 27, 0, 80, 20), 0) << "right of the text";
  // H: both columns inked, the middle of its top row not.
  EXPECT_EQ(Pixel(image, 4, 3)[0], 255);
  EXPECT_EQ(Pixel(image, 12, 3)[0], 255);
  EXPECT_EQ(Pixel(image, 8, 3)[0], 0);
  // Lower case is drawn as capitals; text past the edge is clipped, not a crash.
  Image a = Solid(40, 10, 0, 0, 0), b = Solid(40, 10, 0, 0, 0);
  DrawText(a, 0, 0, "step", 1, kWhite);
  DrawText(b, 0, 0, "STEP", 1, kWhite);
  EXPECT_EQ(a.rgb, b.rgb);
  DrawText(a, 35, 5, "WWWW", 3, kWhite);
  DrawText(a, -10, -10, "~", 1, kWhite);
  ShadeBand(b, 0, 10);
  EXPECT_EQ(Inked(b, 0, 0, 40, 10), 0);
  EXPECT_EQ(Pixel(b, 1, 0)[0], 127) << "the top of the S, at half brightness";
  EXPECT_EQ(Pixel(b, 0, 0)[0], 0);
}

// A video file read back: its frames' mean colours, frame rate and duration.
struct ReadBack {
  int frames = 0;
  double fps = 0;
  double duration = 0;
  int width = 0, height = 0;
  std::string codec;
  std::vector<std::array<double, 3>> mean_rgb;
};

ReadBack Decode(const std::string& path) {
  ReadBack out;
  AVFormatContext* format = nullptr;
  if (avformat_open_input(&format, path.c_str(), nullptr, nullptr) < 0) {
    ADD_FAILURE() << "cannot open " << path;
    return out;
  }
  avformat_find_stream_info(format, nullptr);
  int index = av_find_best_stream(format, AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
  EXPECT_GE(index, 0);
  AVStream* stream = format->streams[index];
  out.fps = av_q2d(stream->avg_frame_rate);
  out.duration = stream->duration * av_q2d(stream->time_base);
  const AVCodec* decoder = avcodec_find_decoder(stream->codecpar->codec_id);
  out.codec = decoder->name;
  AVCodecContext* codec = avcodec_alloc_context3(decoder);
  avcodec_parameters_to_context(codec, stream->codecpar);
  EXPECT_EQ(avcodec_open2(codec, decoder, nullptr), 0);
  out.width = codec->width;
  out.height = codec->height;
  AVPacket* packet = av_packet_alloc();
  AVFrame* frame = av_frame_alloc();
  SwsContext* sws = nullptr;
  auto drain = [&] {
    while (avcodec_receive_frame(codec, frame) == 0) {
      ++out.frames;
      sws = sws_getCachedContext(
          sws, frame->width, frame->height, static_cast<AVPixelFormat>(frame->format), frame->width,
          frame->height, AV_PIX_FMT_RGB24, SWS_BILINEAR, nullptr, nullptr, nullptr);
      std::vector<uint8_t> rgb(static_cast<size_t>(frame->width) * frame->height * 3);
      uint8_t* dst[1] = {rgb.data()};
      int stride[1] = {frame->width * 3};
      sws_scale(sws, frame->data, frame->linesize, 0, frame->height, dst, stride);
      std::array<double, 3> mean{};
      for (size_t i = 0; i < rgb.size(); ++i) mean[i % 3] += rgb[i];
      for (double& m : mean) m /= static_cast<double>(rgb.size() / 3);
      out.mean_rgb.push_back(mean);
    }
  };
  while (av_read_frame(format, packet) >= 0) {
    if (packet->stream_index == index) {
      avcodec_send_packet(codec, packet);
      drain();
    }
    av_packet_unref(packet);
  }
  avcodec_send_packet(codec, nullptr);
  drain();
  sws_freeContext(sws);
  av_frame_free(&frame);
  av_packet_free(&packet);
  avcodec_free_context(&codec);
  avformat_close_input(&format);
  return out;
}

// Nothing but `keep` in `dir` (no temporary file left behind).
std::vector<std::string> Files(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

TEST(VideoWriter, WritesEveryFrameAtTheStatedRateAndOnlyWhenFinished) {
  roar::testing::TempDir dir;
  fs::path path = dir.path() / "colours.mp4";
  auto writer = VideoWriter::Open(path.string(), {.fps = 10, .width = 64, .height = 48});
  ASSERT_TRUE(writer.ok()) << writer.status();
  for (int i = 0; i < 30; ++i) {
    // Red, then green, then blue, ten frames (one second) each; the green ones at another size
    // are scaled.
    Image frame = i < 10   ? Solid(64, 48, 220, 20, 20)
                  : i < 20 ? Solid(128, 96, 20, 220, 20)
                           : Solid(64, 48, 20, 20, 220);
    ROAR_ASSERT_OK((*writer)->Add(frame));
  }
  EXPECT_EQ((*writer)->frames(), 30);
  EXPECT_FALSE(fs::exists(path)) << "written beside it until finished";
  ROAR_ASSERT_OK((*writer)->Finish());
  EXPECT_EQ(Files(dir.path()), std::vector<std::string>{"colours.mp4"});
  EXPECT_EQ((*writer)->codec(), "libx264");
  EXPECT_GE((*writer)->encode_seconds(), 0.0);

  ReadBack video = Decode(path.string());
  EXPECT_EQ(video.frames, 30);
  EXPECT_DOUBLE_EQ(video.fps, 10);
  EXPECT_NEAR(video.duration, 3.0, 0.11);
  EXPECT_EQ(video.width, 64);
  EXPECT_EQ(video.height, 48);
  EXPECT_EQ(video.codec, "h264");
  ASSERT_EQ(video.mean_rgb.size(), 30u);
  for (int i : {0, 9, 10, 19, 20, 29}) {
    int bright = i < 10 ? 0 : i < 20 ? 1 : 2;
    for (int c = 0; c < 3; ++c) {
      if (c == bright) {
        EXPECT_GT(video.mean_rgb[i][c], 180) << "frame " << i << " channel " << c;
      } else {
        EXPECT_LT(video.mean_rgb[i][c], 60) << "frame " << i << " channel " << c;
      }
    }
  }
}

TEST(VideoWriter, AnUnfinishedVideoLeavesNothing) {
  roar::testing::TempDir dir;
  fs::path path = dir.path() / "unfinished.mp4";
  {
    auto writer = VideoWriter::Open(path.string(), {.fps = 25, .width = 32, .height = 32});
    ASSERT_TRUE(writer.ok()) << writer.status();
    ROAR_ASSERT_OK((*writer)->Add(Solid(32, 32, 1, 2, 3)));
    EXPECT_EQ(Files(dir.path()).size(), 1u) << "the temporary file";
  }
  EXPECT_TRUE(Files(dir.path()).empty());
  // Finishing without frames is an error and leaves nothing either.
  auto empty = VideoWriter::Open(path.string(), {});
  ASSERT_TRUE(empty.ok());
  EXPECT_EQ((*empty)->Finish().code(), absl::StatusCode::kFailedPrecondition);
  empty->reset();
  EXPECT_TRUE(Files(dir.path()).empty());
}

TEST(VideoWriter, PathsThatCannotBeWrittenAreNamed) {
  roar::testing::TempDir dir;
  auto missing_dir = VideoWriter::Open((dir.path() / "no/such/dir/run.mp4").string());
  EXPECT_EQ(missing_dir.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(missing_dir.status().message().find("cannot write video '" +
                                                (dir.path() / "no/such/dir/run.mp4").string()),
            std::string::npos)
      << missing_dir.status();
  EXPECT_NE(missing_dir.status().message().find("No such file or directory"), std::string::npos)
      << missing_dir.status();
  auto a_dir = VideoWriter::Open(dir.path().string());
  EXPECT_FALSE(a_dir.ok());
  auto no_container = VideoWriter::Open((dir.path() / "run.nothing").string());
  EXPECT_EQ(no_container.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(no_container.status().message().find("cannot tell the container"), std::string::npos);
  EXPECT_EQ(VideoWriter::Open((dir.path() / "r.mp4").string(), {.fps = 0}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(VideoWriter::Open((dir.path() / "r.mp4").string(), {.width = 4}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(Files(dir.path()).empty());
}

std::string Data(const std::string& name) { return std::string(ROAR_EXEC_TEST_DATA) + "/" + name; }

TEST(ExecVideo, ExecFilmsTheActionCaptionedAtTheStatedRate) {
  roar::testing::TempDir dir;
  fs::path video = dir.path() / "stir.mp4";
  auto r = roar::testing::RunCommand(
      {ROAR_ROBOT_BINARY, "exec", "--scene", Data("stir.scene.json"), "--action",
       "stir(bowl,spoon)", "--video", video.string(), "--video-fps", "20", "--video-size",
       "320x240", "--trajectory", (dir.path() / "t.csv").string(), "--events",
       (dir.path() / "e.json").string()},
      std::chrono::seconds(600));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("video " + video.string() + ": "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" fps (320x240, libx264)"), std::string::npos) << r.out;
  ReadBack back = Decode(video.string());
  EXPECT_DOUBLE_EQ(back.fps, 20);
  EXPECT_EQ(back.width, 320);
  // As long as the simulated action, plus the one-second ending.
  std::ifstream csv(dir.path() / "t.csv");
  std::string line, first, last;
  std::getline(csv, line);  // the header
  while (std::getline(csv, line)) (first.empty() ? first : last) = line;
  ASSERT_FALSE(last.empty());
  double simulated =
      std::stod(last.substr(0, last.find(','))) - std::stod(first.substr(0, first.find(',')));
  EXPECT_NEAR(back.duration, simulated + 1.0, 0.25) << r.out;
  EXPECT_NEAR(back.frames, 20 * (simulated + 1.0), 6);
}

TEST(ExecVideo, AVideoPathThatCannotBeWrittenStopsBeforeAnythingRuns) {
  roar::testing::TempDir dir;
  fs::path video = dir.path() / "missing" / "stir.mp4";
  auto r = roar::testing::RunCommand({ROAR_ROBOT_BINARY, "exec", "--scene", Data("stir.scene.json"),
                                      "--action", "stir(bowl,spoon)", "--video", video.string(),
                                      "--trajectory", (dir.path() / "t.csv").string(), "--events",
                                      (dir.path() / "e.json").string()});
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find("roar-robot exec: cannot write video '" + video.string() + "'"),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(Files(dir.path()).empty()) << "no trajectory, no event log, no video";
  auto bad_size = roar::testing::RunCommand(
      {ROAR_ROBOT_BINARY, "exec", "--scene", Data("stir.scene.json"), "--action",
       "stir(bowl,spoon)", "--video", (dir.path() / "v.mp4").string(), "--video-size", "big"});
  EXPECT_EQ(bad_size.exit_code, 2);
  EXPECT_NE(bad_size.err.find("--video-size 'big'"), std::string::npos) << bad_size.err;
  EXPECT_TRUE(Files(dir.path()).empty());
}

}  // namespace
}  // namespace roar::exec
