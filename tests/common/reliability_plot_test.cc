// Tests of the reliability-diagram PNG writer: the image read back with libpng.
#include "roar/common/reliability_plot.h"

#include <gtest/gtest.h>
#include <png.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

namespace roar::common {
namespace {

// Colours as the writer draws them: the frames of both panels are the only pure black.
struct Rgb {
  int r, g, b;
  bool operator==(const Rgb&) const = default;
};
constexpr Rgb kBlack{0, 0, 0};
constexpr Rgb kDiagonal{140, 140, 140};
constexpr Rgb kFirstSeries{0, 114, 178};
constexpr Rgb kSecondSeries{213, 94, 0};

// An RGB image read back from a PNG file.
struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;
  Rgb At(int x, int y) const {
    const uint8_t* p = &rgb[(static_cast<size_t>(y) * width + x) * 3];
    return {p[0], p[1], p[2]};
  }
};

// Reads `path` as 8-bit RGB with libpng's simplified API; fails the test when it cannot.
Image ReadPng(const std::string& path) {
  png_image png;
  std::memset(&png, 0, sizeof(png));
  png.version = PNG_IMAGE_VERSION;
  Image image;
  if (!png_image_begin_read_from_file(&png, path.c_str())) {
    ADD_FAILURE() << "cannot read " << path << ": " << png.message;
    return image;
  }
  png.format = PNG_FORMAT_RGB;
  image.rgb.resize(PNG_IMAGE_SIZE(png));
  if (!png_image_finish_read(&png, nullptr, image.rgb.data(), 0, nullptr)) {
    ADD_FAILURE() << "cannot decode " << path << ": " << png.message;
    png_image_free(&png);
    return image;
  }
  image.width = static_cast<int>(png.width);
  image.height = static_cast<int>(png.height);
  return image;
}

// The pixel frames of the diagram (x0..x1, y0..y1) and of the histogram under it (same
// columns, hy0..hy1), found from the image alone: the first black runs met scanning down the
// middle column and then right along the diagram's middle row.
struct Frames {
  int x0 = -1, x1 = -1, y0 = -1, y1 = -1, hy0 = -1, hy1 = -1;
  // The pixel of probability p and observed share q in the diagram.
  int X(double p) const { return static_cast<int>(std::lround(x0 + p * (x1 - x0))); }
  int Y(double q) const { return static_cast<int>(std::lround(y1 - q * (y1 - y0))); }
};

// The first black pixel at or after `from` along a column (vertical) or row, or -1.
int NextBlack(const Image& image, int fixed, int from, bool vertical) {
  const int end = vertical ? image.height : image.width;
  for (int i = from; i < end; ++i) {
    if ((vertical ? image.At(fixed, i) : image.At(i, fixed)) == kBlack) return i;
  }
  return -1;
}

// The frames of `image`; fields stay -1 when a frame is missing.
Frames FindFrames(const Image& image) {
  Frames f;
  const int column = image.width / 2;
  int edges[4];
  int from = 0;
  for (int& edge : edges) {
    edge = NextBlack(image, column, from, true);
    if (edge < 0) return f;
    from = edge + 1;
    while (from < image.height && image.At(column, from) == kBlack) ++from;  // thick edges
  }
  f.y0 = edges[0], f.y1 = edges[1], f.hy0 = edges[2], f.hy1 = edges[3];
  const int row = (f.y0 + f.y1) / 2;
  f.x0 = NextBlack(image, row, 0, false);
  if (f.x0 >= 0) f.x1 = NextBlack(image, row, f.x0 + 1, false);
  return f;
}

// Whether pixel (x, y) or one of its 8 neighbours has `colour`.
bool NearHas(const Image& image, int x, int y, Rgb colour) {
  for (int dy = -1; dy <= 1; ++dy) {
    for (int dx = -1; dx <= 1; ++dx) {
      if (image.At(x + dx, y + dy) == colour) return true;
    }
  }
  return false;
}

ReliabilityBin Bin(double lower, double upper, double mean, double rate, double weight) {
  return {lower, upper, mean, rate, weight, static_cast<uint64_t>(weight)};
}

// A model with a light bin above the diagonal and a heavy one below, and a base rate well
// away from the diagonal, so the diagonal's pixels at 0.1, 0.3, 0.6 and 0.9 are uncovered.
ReliabilityPlot TwoSeriesPlot() {
  ReliabilityPlot plot;
  plot.title = "THOR_U valid, 40 held-out cells";
  plot.series.push_back(
      {"model 3 (ha)", {Bin(0, 0.5, 0.25, 0.6, 10), Bin(0.5, 1, 0.8, 0.2, 30)}, 0.425});
  plot.series.push_back({"base rate", {Bin(0.3, 0.4, 0.35, 0.1, 40)}, 0.25});
  return plot;
}

class ReliabilityPlotTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("roar-reliability-plot-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  std::filesystem::path dir_;
};

TEST_F(ReliabilityPlotTest, WritesAnRgbPngOfTheRequestedSize) {
  ASSERT_TRUE(WriteReliabilityPng(TwoSeriesPlot(), Path("a.png"), 640, 720).ok());
  const Image image = ReadPng(Path("a.png"));
  EXPECT_EQ(image.width, 640);
  EXPECT_EQ(image.height, 720);
  ASSERT_TRUE(WriteReliabilityPng(TwoSeriesPlot(), Path("b.png")).ok());
  const Image defaults = ReadPng(Path("b.png"));
  EXPECT_EQ(defaults.width, 800);
  EXPECT_EQ(defaults.height, 900);
}

TEST_F(ReliabilityPlotTest, DrawsTheDiagonalOfPerfectCalibration) {
  ASSERT_TRUE(WriteReliabilityPng(TwoSeriesPlot(), Path("d.png")).ok());
  const Image image = ReadPng(Path("d.png"));
  const Frames f = FindFrames(image);
  ASSERT_GT(f.x1, f.x0 + 100) << "diagram frame not found";
  ASSERT_GT(f.y1, f.y0 + 100) << "diagram frame not found";
  ASSERT_GT(f.hy1, f.hy0 + 20) << "histogram frame not found";
  for (double t : {0.1, 0.3, 0.6, 0.9}) {
    EXPECT_TRUE(NearHas(image, f.X(t), f.Y(t), kDiagonal)) << "no diagonal at " << t;
    // ... and it is a line, not a filled area: a tenth of the way off it is background.
    EXPECT_FALSE(NearHas(image, f.X(t), f.Y(t + (t < 0.5 ? 0.1 : -0.1)), kDiagonal)) << t;
  }
}

TEST_F(ReliabilityPlotTest, DrawsEachSeriesPointWhereItsBinLiesInItsColour) {
  ASSERT_TRUE(WriteReliabilityPng(TwoSeriesPlot(), Path("s.png")).ok());
  const Image image = ReadPng(Path("s.png"));
  const Frames f = FindFrames(image);
  ASSERT_GT(f.x1, f.x0 + 100) << "diagram frame not found";
  EXPECT_EQ(image.At(f.X(0.8), f.Y(0.2)), kFirstSeries);
  EXPECT_EQ(image.At(f.X(0.25), f.Y(0.6)), kFirstSeries);
  EXPECT_EQ(image.At(f.X(0.35), f.Y(0.1)), kSecondSeries);
  // The heavier bin's point is larger: 4 pixels off its centre is still the colour.
  EXPECT_EQ(image.At(f.X(0.8) + 4, f.Y(0.2)), kFirstSeries);
  // Nothing in the series colours where there is no bin.
  EXPECT_FALSE(NearHas(image, f.X(0.8), f.Y(0.6), kFirstSeries));
  EXPECT_FALSE(NearHas(image, f.X(0.8), f.Y(0.6), kSecondSeries));
}

// Rows from the bottom of the histogram up to the top of the bar at probability `p`.
int BarHeight(const Image& image, const Frames& f, double p) {
  int height = 0;
  for (int y = f.hy1 - 1; y > f.hy0 && !(image.At(f.X(p), y) == Rgb{255, 255, 255}); --y) {
    ++height;
  }
  return height;
}

TEST_F(ReliabilityPlotTest, HistogramBarsFollowTheFirstSeriesWeights) {
  ASSERT_TRUE(WriteReliabilityPng(TwoSeriesPlot(), Path("h.png")).ok());
  const Image image = ReadPng(Path("h.png"));
  const Frames f = FindFrames(image);
  ASSERT_GT(f.hy1, f.hy0 + 20) << "histogram frame not found";
  // Weights 10 on [0, 0.5) and 30 on [0.5, 1), on a linear scale (they are within 20x).
  const int light = BarHeight(image, f, 0.3), heavy = BarHeight(image, f, 0.7);
  EXPECT_GT(light, 5);
  EXPECT_NEAR(heavy, 3.0 * light, 0.1 * heavy);
}

// The number of pixels of a dark (text) colour in the rectangle [x0, x1) x [y0, y1).
int DarkPixels(const Image& image, int x0, int y0, int x1, int y1) {
  int n = 0;
  for (int y = std::max(0, y0); y < std::min(y1, image.height); ++y) {
    for (int x = std::max(0, x0); x < std::min(x1, image.width); ++x) {
      const Rgb p = image.At(x, y);
      n += p.r < 80 && p.g < 80 && p.b < 80 && !(p == kBlack);
    }
  }
  return n;
}

TEST_F(ReliabilityPlotTest, PutsTheLegendInTheFreeTopLeftCorner) {
  ASSERT_TRUE(WriteReliabilityPng(TwoSeriesPlot(), Path("l.png")).ok());
  const Image image = ReadPng(Path("l.png"));
  const Frames f = FindFrames(image);
  ASSERT_GT(f.x1, f.x0 + 100) << "diagram frame not found";
  const int right = f.X(0.6), bottom = f.Y(0.8);
  EXPECT_GT(DarkPixels(image, f.x0 + 1, f.y0 + 1, right, bottom), 300) << "no legend text";
  int swatch = 0;  // the series' swatches in their colours
  for (int y = f.y0 + 1; y < bottom; ++y) {
    for (int x = f.x0 + 1; x < f.X(0.15); ++x) {
      swatch += image.At(x, y) == kFirstSeries || image.At(x, y) == kSecondSeries;
    }
  }
  EXPECT_GT(swatch, 20);
  // That text is the legend's: the free bottom-right corner holds none.
  EXPECT_EQ(DarkPixels(image, f.X(0.6), f.Y(0.15), f.x1, f.y1), 0);
}

TEST_F(ReliabilityPlotTest, MovesTheLegendAboveTheDiagramWhenEveryCornerIsTaken) {
  ReliabilityPlot plot = TwoSeriesPlot();
  plot.series[0].bins = {Bin(0, 0.1, 0.05, 0.95, 1), Bin(0.1, 0.2, 0.15, 0.1, 1),
                         Bin(0.8, 0.9, 0.85, 0.9, 1), Bin(0.9, 1, 0.95, 0.05, 1)};
  ASSERT_TRUE(WriteReliabilityPng(plot, Path("m.png")).ok());
  const Image image = ReadPng(Path("m.png"));
  const Frames f = FindFrames(image);
  ASSERT_GT(f.x1, f.x0 + 100) << "diagram frame not found";
  // Above the frame, the legend's swatches, and its text besides the title's.
  int swatch = 0;
  for (int y = 0; y < f.y0; ++y) {
    for (int x = f.x0; x < f.X(0.2); ++x) swatch += image.At(x, y) == kFirstSeries;
  }
  EXPECT_GT(swatch, 20);
  ASSERT_TRUE(WriteReliabilityPng(TwoSeriesPlot(), Path("free.png")).ok());
  const Image free = ReadPng(Path("free.png"));
  const Frames g = FindFrames(free);
  EXPECT_GT(DarkPixels(image, 0, 0, image.width, f.y0),
            DarkPixels(free, 0, 0, free.width, g.y0) + 300);
  // The points stay visible in the corners.
  EXPECT_EQ(image.At(f.X(0.05), f.Y(0.95)), kFirstSeries);
  EXPECT_EQ(image.At(f.X(0.95), f.Y(0.05)), kFirstSeries);
}

TEST_F(ReliabilityPlotTest, DrawsTheTitleAndAxisNames) {
  ASSERT_TRUE(WriteReliabilityPng(TwoSeriesPlot(), Path("t.png")).ok());
  const Image image = ReadPng(Path("t.png"));
  const Frames f = FindFrames(image);
  ASSERT_GT(f.hy1, f.hy0 + 20) << "histogram frame not found";
  EXPECT_GT(DarkPixels(image, 0, 0, image.width, f.y0 - 1), 300) << "title";
  EXPECT_GT(DarkPixels(image, 0, f.hy1 + 1, image.width, image.height), 300) << "x ticks, name";
  EXPECT_GT(DarkPixels(image, 0, f.y0, f.x0 - 1, f.y1), 300) << "y ticks, name";
}

TEST_F(ReliabilityPlotTest, RejectsAnEmptyPlot) {
  absl::Status st = WriteReliabilityPng(ReliabilityPlot{}, Path("e.png"));
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << st;
  EXPECT_FALSE(std::filesystem::exists(Path("e.png")));

  ReliabilityPlot weightless;
  weightless.series.push_back({"model", {Bin(0, 1, 0.5, 0.5, 0)}, 0});
  st = WriteReliabilityPng(weightless, Path("e.png"));
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << st;

  ReliabilityPlot binless;
  binless.series.push_back({"model 7", {}, 0});
  st = WriteReliabilityPng(binless, Path("e.png"));
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << st;
  EXPECT_NE(st.message().find("'model 7'"), std::string::npos) << st;
}

TEST_F(ReliabilityPlotTest, RejectsABinOutsideTheUnitIntervalNamingSeriesAndBin) {
  ReliabilityPlot plot = TwoSeriesPlot();
  plot.series[1].bins = {Bin(0, 0.5, 0.2, 0.2, 1), Bin(0.5, 0.9, 0.7, 0.6, 1),
                         Bin(0.9, 1, 1.5, 0.9, 1)};
  const absl::Status st = WriteReliabilityPng(plot, Path("x.png"));
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << st;
  EXPECT_NE(st.message().find("'base rate' bin 2"), std::string::npos) << st;
  EXPECT_NE(st.message().find("mean_predicted 1.5"), std::string::npos) << st;
  EXPECT_FALSE(std::filesystem::exists(Path("x.png")));
}

TEST_F(ReliabilityPlotTest, RejectsNonFiniteValuesNamingSeriesAndBin) {
  ReliabilityPlot plot = TwoSeriesPlot();
  plot.series[0].bins[1].observed_rate = std::numeric_limits<double>::quiet_NaN();
  absl::Status st = WriteReliabilityPng(plot, Path("n.png"));
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << st;
  EXPECT_NE(st.message().find("'model 3 (ha)' bin 1"), std::string::npos) << st;
  EXPECT_NE(st.message().find("observed_rate"), std::string::npos) << st;

  plot = TwoSeriesPlot();
  plot.series[1].bins[0].weight = std::numeric_limits<double>::infinity();
  st = WriteReliabilityPng(plot, Path("n.png"));
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << st;
  EXPECT_NE(st.message().find("'base rate' bin 0: weight"), std::string::npos) << st;

  plot = TwoSeriesPlot();
  plot.series[0].ece = std::nan("");
  st = WriteReliabilityPng(plot, Path("n.png"));
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << st;
  EXPECT_NE(st.message().find("ece"), std::string::npos) << st;
}

TEST_F(ReliabilityPlotTest, RejectsAnImageTooSmallToRead) {
  const absl::Status st = WriteReliabilityPng(TwoSeriesPlot(), Path("tiny.png"), 50, 50);
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << st;
}

TEST_F(ReliabilityPlotTest, ReportsAnUnwritableFileAsInternalNamingIt) {
  const absl::Status st = WriteReliabilityPng(TwoSeriesPlot(), "/nonexistent/dir/x.png");
  EXPECT_EQ(st.code(), absl::StatusCode::kInternal) << st;
  EXPECT_NE(st.message().find("/nonexistent/dir/x.png"), std::string::npos) << st;
}

}  // namespace
}  // namespace roar::common
