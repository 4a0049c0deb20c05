// Reliability diagrams drawn into an RGB buffer (anti-aliased lines and discs, a built-in
// 5x7 bitmap font) and written as PNG with libpng's simplified API.
#include "roar/common/reliability_plot.h"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"

namespace roar::common {
namespace {

// An 8-bit RGB colour.
struct Rgb {
  uint8_t r, g, b;
  bool operator==(const Rgb&) const = default;
};

constexpr Rgb kWhite{255, 255, 255};
constexpr Rgb kFrame{0, 0, 0};  // only the panel frames and ticks are pure black
constexpr Rgb kText{34, 34, 34};
constexpr Rgb kGrid{226, 226, 226};
constexpr Rgb kDiagonal{140, 140, 140};
constexpr Rgb kLegendBorder{185, 185, 185};
// Series colours in order (Okabe-Ito, distinguishable with colour-blindness; no yellow,
// which vanishes on white).
constexpr Rgb kPalette[] = {{0, 114, 178}, {213, 94, 0},   {0, 158, 115}, {204, 121, 167},
                            {230, 159, 0}, {86, 180, 233}, {90, 90, 90}};
// The colour of the series `index`.
Rgb SeriesColour(size_t index) { return kPalette[index % std::size(kPalette)]; }

constexpr int kMinSide = 200, kMaxSide = 10000;

// A glyph of the built-in font: 7 rows of 5 columns, '#' = ink. Glyphs that `descend`
// (g, p, q, y, the comma, the underscore) are drawn two rows lower, below the baseline.
struct Glyph {
  char c;
  bool descends;
  const char* rows[7];
};

// clang-format off
constexpr Glyph kGlyphs[] = {
  {' ', false, {".....", ".....", ".....", ".....", ".....", ".....", "....."}},
  {'0', false, {".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."}},
  {'1', false, {"..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."}},
  {'2', false, {".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"}},
  {'3', false, {"#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###."}},
  {'4', false, {"...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."}},
  {'5', false, {"#####", "#....", "####.", "....#", "....#", "#...#", ".###."}},
  {'6', false, {"..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."}},
  {'7', false, {"#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."}},
  {'8', false, {".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."}},
  {'9', false, {".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."}},
  {'A', false, {".###.", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"}},
  {'B', false, {"####.", "#...#", "#...#", "####.", "#...#", "#...#", "####."}},
  {'C', false, {".###.", "#...#", "#....", "#....", "#....", "#...#", ".###."}},
  {'D', false, {"###..", "#..#.", "#...#", "#...#", "#...#", "#..#.", "###.."}},
  {'E', false, {"#####", "#....", "#....", "####.", "#....", "#....", "#####"}},
  {'F', false, {"#####", "#....", "#....", "####.", "#....", "#....", "#...."}},
  {'G', false, {".###.", "#...#", "#....", "#.###", "#...#", "#...#", ".####"}},
  {'H', false, {"#...#", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"}},
  {'I', false, {".###.", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."}},
  {'J', false, {"..###", "...#.", "...#.", "...#.", "...#.", "#..#.", ".##.."}},
  {'K', false, {"#...#", "#..#.", "#.#..", "##...", "#.#..", "#..#.", "#...#"}},
  {'L', false, {"#....", "#....", "#....", "#....", "#....", "#....", "#####"}},
  {'M', false, {"#...#", "##.##", "#.#.#", "#.#.#", "#...#", "#...#", "#...#"}},
  {'N', false, {"#...#", "#...#", "##..#", "#.#.#", "#..##", "#...#", "#...#"}},
  {'O', false, {".###.", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."}},
  {'P', false, {"####.", "#...#", "#...#", "####.", "#....", "#....", "#...."}},
  {'Q', false, {".###.", "#...#", "#...#", "#...#", "#.#.#", "#..#.", ".##.#"}},
  {'R', false, {"####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#"}},
  {'S', false, {".####", "#....", "#....", ".###.", "....#", "....#", "####."}},
  {'T', false, {"#####", "..#..", "..#..", "..#..", "..#..", "..#..", "..#.."}},
  {'U', false, {"#...#", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."}},
  {'V', false, {"#...#", "#...#", "#...#", "#...#", "#...#", ".#.#.", "..#.."}},
  {'W', false, {"#...#", "#...#", "#...#", "#.#.#", "#.#.#", "#.#.#", ".#.#."}},
  {'X', false, {"#...#", "#...#", ".#.#.", "..#..", ".#.#.", "#...#", "#...#"}},
  {'Y', false, {"#...#", "#...#", ".#.#.", "..#..", "..#..", "..#..", "..#.."}},
  {'Z', false, {"#####", "....#", "...#.", "..#..", ".#...", "#....", "#####"}},
  {'a', false, {".....", ".....", ".###.", "....#", ".####", "#...#", ".####"}},
  {'b', false, {"#....", "#....", "#.##.", "##..#", "#...#", "#...#", "####."}},
  {'c', false, {".....", ".....", ".###.", "#....", "#....", "#...#", ".###."}},
  {'d', false, {"....#", "....#", ".##.#", "#..##", "#...#", "#...#", ".####"}},
  {'e', false, {".....", ".....", ".###.", "#...#", "#####", "#....", ".###."}},
  {'f', false, {"..##.", ".#..#", ".#...", "###..", ".#...", ".#...", ".#..."}},
  {'g', true,  {".####", "#...#", "#...#", "#...#", ".####", "....#", ".###."}},
  {'h', false, {"#....", "#....", "#.##.", "##..#", "#...#", "#...#", "#...#"}},
  {'i', false, {"..#..", ".....", ".##..", "..#..", "..#..", "..#..", ".###."}},
  {'j', false, {"...#.", ".....", "..##.", "...#.", "...#.", "#..#.", ".##.."}},
  {'k', false, {"#....", "#....", "#..#.", "#.#..", "##...", "#.#..", "#..#."}},
  {'l', false, {".##..", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."}},
  {'m', false, {".....", ".....", "##.#.", "#.#.#", "#.#.#", "#...#", "#...#"}},
  {'n', false, {".....", ".....", "#.##.", "##..#", "#...#", "#...#", "#...#"}},
  {'o', false, {".....", ".....", ".###.", "#...#", "#...#", "#...#", ".###."}},
  {'p', true,  {"####.", "#...#", "#...#", "#...#", "####.", "#....", "#...."}},
  {'q', true,  {".####", "#...#", "#...#", "#...#", ".####", "....#", "....#"}},
  {'r', false, {".....", ".....", "#.##.", "##..#", "#....", "#....", "#...."}},
  {'s', false, {".....", ".....", ".####", "#....", ".###.", "....#", "####."}},
  {'t', false, {".#...", ".#...", "###..", ".#...", ".#...", ".#..#", "..##."}},
  {'u', false, {".....", ".....", "#...#", "#...#", "#...#", "#..##", ".##.#"}},
  {'v', false, {".....", ".....", "#...#", "#...#", "#...#", ".#.#.", "..#.."}},
  {'w', false, {".....", ".....", "#...#", "#...#", "#.#.#", "#.#.#", ".#.#."}},
  {'x', false, {".....", ".....", "#...#", ".#.#.", "..#..", ".#.#.", "#...#"}},
  {'y', true,  {"#...#", "#...#", "#...#", "#...#", ".####", "....#", ".###."}},
  {'z', false, {".....", ".....", "#####", "...#.", "..#..", ".#...", "#####"}},
  {'.', false, {".....", ".....", ".....", ".....", ".....", ".##..", ".##.."}},
  {',', true,  {".....", ".....", ".....", ".....", ".##..", "..#..", ".#..."}},
  {':', false, {".....", ".##..", ".##..", ".....", ".##..", ".##..", "....."}},
  {';', false, {".....", ".##..", ".##..", ".....", ".##..", "..#..", ".#..."}},
  {'(', false, {"...#.", "..#..", ".#...", ".#...", ".#...", "..#..", "...#."}},
  {')', false, {".#...", "..#..", "...#.", "...#.", "...#.", "..#..", ".#..."}},
  {'[', false, {".###.", ".#...", ".#...", ".#...", ".#...", ".#...", ".###."}},
  {']', false, {".###.", "...#.", "...#.", "...#.", "...#.", "...#.", ".###."}},
  {'-', false, {".....", ".....", ".....", ".####", ".....", ".....", "....."}},
  {'_', true,  {".....", ".....", ".....", ".....", ".....", "#####", "....."}},
  {'%', false, {"##...", "##..#", "...#.", "..#..", ".#...", "#..##", "...##"}},
  {'/', false, {".....", "....#", "...#.", "..#..", ".#...", "#....", "....."}},
  {'=', false, {".....", ".....", "#####", ".....", "#####", ".....", "....."}},
  {'+', false, {".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."}},
  {'<', false, {"...#.", "..#..", ".#...", "#....", ".#...", "..#..", "...#."}},
  {'>', false, {".#...", "..#..", "...#.", "....#", "...#.", "..#..", ".#..."}},
  {'\'', false, {"..#..", "..#..", ".#...", ".....", ".....", ".....", "....."}},
  {'"', false, {".#.#.", ".#.#.", ".#.#.", ".....", ".....", ".....", "....."}},
  {'!', false, {"..#..", "..#..", "..#..", "..#..", "..#..", ".....", "..#.."}},
  {'?', false, {".###.", "#...#", "....#", "...#.", "..#..", ".....", "..#.."}},
  {'*', false, {".....", "..#..", "#.#.#", ".###.", "#.#.#", "..#..", "....."}},
  {'#', false, {".#.#.", ".#.#.", "#####", ".#.#.", "#####", ".#.#.", ".#.#."}},
  {'&', false, {".##..", "#..#.", "#.#..", ".#...", "#.#.#", "#..#.", ".##.#"}},
  {'|', false, {"..#..", "..#..", "..#..", "..#..", "..#..", "..#..", "..#.."}},
};
// Drawn for any character the font lacks.
constexpr Glyph kBox =
  {'\0', false, {"#####", "#...#", "#...#", "#...#", "#...#", "#...#", "#####"}};
// clang-format on

constexpr int kGlyphAdvance = 6;  // font pixels from one glyph to the next
constexpr int kLineHeight = 9;    // font pixels of a text line, descenders included

// The glyph of an ASCII character, or the box.
const Glyph& GlyphFor(char c) {
  for (const Glyph& g : kGlyphs) {
    if (g.c == c) return g;
  }
  return kBox;
}

// Splits UTF-8 `text` into one character per code point; non-ASCII ones become '\0' (a box).
std::string Characters(std::string_view text) {
  std::string out;
  for (char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x80) {
      out += c;
    } else if (byte >= 0xC0) {  // the lead byte of a multi-byte sequence
      out += '\0';
    }
  }
  return out;
}

// Width in pixels of `text` drawn at `scale`.
int TextWidth(std::string_view text, int scale) {
  const int n = static_cast<int>(Characters(text).size());
  return n == 0 ? 0 : (n * kGlyphAdvance - 1) * scale;
}

// `text` cut to at most `max_width` pixels at `scale`, ending in ".." when cut.
std::string FitText(std::string_view text, int max_width, int scale) {
  std::string chars = Characters(text);
  if (TextWidth(chars, scale) <= max_width) return chars;
  while (!chars.empty() && TextWidth(chars + "..", scale) > max_width) chars.pop_back();
  return chars + "..";
}

// `value` with `decimals` digits after the point.
std::string Fixed(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  return buffer;
}

// `colour` mixed with white; `amount` 0 keeps the colour, 1 gives white.
Rgb Tint(Rgb colour, double amount) {
  auto mix = [amount](uint8_t c) { return static_cast<uint8_t>(c + (255 - c) * amount + 0.5); };
  return {mix(colour.r), mix(colour.g), mix(colour.b)};
}

// An RGB image being drawn. Coordinates are pixel centres, (0, 0) the top-left pixel.
class Canvas {
 public:
  Canvas(int width, int height)
      : width_(width), height_(height), rgb_(static_cast<size_t>(width) * height * 3, 255) {}

  int width() const { return width_; }
  int height() const { return height_; }
  const std::vector<uint8_t>& rgb() const { return rgb_; }
  // The colour of pixel (x, y), white outside the image.
  Rgb Pixel(int x, int y) const {
    if (x < 0 || y < 0 || x >= width_ || y >= height_) return {255, 255, 255};
    const uint8_t* p = &rgb_[(static_cast<size_t>(y) * width_ + x) * 3];
    return {p[0], p[1], p[2]};
  }

  // Mixes `colour` into pixel (x, y) with opacity `alpha` in [0, 1]; pixels outside are
  // ignored, so callers may draw across the border.
  void Blend(int x, int y, Rgb colour, double alpha);
  // Fills the pixels [x0, x1] x [y0, y1].
  void FillRect(int x0, int y0, int x1, int y1, Rgb colour);
  // Outlines the pixels [x0, x1] x [y0, y1] with one-pixel lines.
  void StrokeRect(int x0, int y0, int x1, int y1, Rgb colour);
  // Draws an anti-aliased segment with round ends, `half` pixels either side of its axis.
  void Line(double x0, double y0, double x1, double y1, double half, Rgb colour);
  // Draws an anti-aliased filled disc.
  void Disc(double cx, double cy, double radius, Rgb colour);
  // Draws `text` with the top-left of its first glyph at (x, y), each font pixel a square of
  // `scale` pixels. `upward` turns it a quarter counter-clockwise: it then reads bottom to
  // top from (x, y), the glyphs' tops facing left.
  void Text(int x, int y, std::string_view text, int scale, Rgb colour, bool upward = false);

 private:
  // Blends `colour` into the pixels of the box [xa, xb] x [ya, yb], each with the opacity
  // `coverage(x, y)` gives for it.
  template <typename Coverage>
  void Shade(double xa, double ya, double xb, double yb, Rgb colour, Coverage coverage);

  int width_, height_;
  std::vector<uint8_t> rgb_;
};

void Canvas::Blend(int x, int y, Rgb colour, double alpha) {
  if (x < 0 || y < 0 || x >= width_ || y >= height_ || alpha <= 0) return;
  alpha = std::min(alpha, 1.0);
  uint8_t* p = &rgb_[(static_cast<size_t>(y) * width_ + x) * 3];
  const uint8_t c[3] = {colour.r, colour.g, colour.b};
  for (int i = 0; i < 3; ++i) {
    p[i] = static_cast<uint8_t>(c[i] * alpha + p[i] * (1 - alpha) + 0.5);
  }
}

void Canvas::FillRect(int x0, int y0, int x1, int y1, Rgb colour) {
  for (int y = std::max(y0, 0); y <= std::min(y1, height_ - 1); ++y) {
    for (int x = std::max(x0, 0); x <= std::min(x1, width_ - 1); ++x) Blend(x, y, colour, 1);
  }
}

void Canvas::StrokeRect(int x0, int y0, int x1, int y1, Rgb colour) {
  FillRect(x0, y0, x1, y0, colour);
  FillRect(x0, y1, x1, y1, colour);
  FillRect(x0, y0, x0, y1, colour);
  FillRect(x1, y0, x1, y1, colour);
}

template <typename Coverage>
void Canvas::Shade(double xa, double ya, double xb, double yb, Rgb colour, Coverage coverage) {
  const int x0 = std::max(0, static_cast<int>(std::floor(xa)));
  const int x1 = std::min(width_ - 1, static_cast<int>(std::ceil(xb)));
  const int y0 = std::max(0, static_cast<int>(std::floor(ya)));
  const int y1 = std::min(height_ - 1, static_cast<int>(std::ceil(yb)));
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) Blend(x, y, colour, coverage(x, y));
  }
}

void Canvas::Line(double x0, double y0, double x1, double y1, double half, Rgb colour) {
  const double dx = x1 - x0, dy = y1 - y0, length2 = dx * dx + dy * dy;
  const double reach = half + 1;
  // A pixel's opacity falls from 1 to 0 over the pixel either side of the stroke's edge.
  Shade(std::min(x0, x1) - reach, std::min(y0, y1) - reach, std::max(x0, x1) + reach,
        std::max(y0, y1) + reach, colour, [&](int x, int y) {
          const double t =
              length2 > 0 ? std::clamp(((x - x0) * dx + (y - y0) * dy) / length2, 0.0, 1.0) : 0;
          const double d = std::hypot(x - (x0 + t * dx), y - (y0 + t * dy));
          return std::clamp(half + 0.5 - d, 0.0, 1.0);
        });
}

void Canvas::Disc(double cx, double cy, double radius, Rgb colour) {
  const double reach = radius + 1;
  Shade(cx - reach, cy - reach, cx + reach, cy + reach, colour, [&](int x, int y) {
    return std::clamp(radius + 0.5 - std::hypot(x - cx, y - cy), 0.0, 1.0);
  });
}

void Canvas::Text(int x, int y, std::string_view text, int scale, Rgb colour, bool upward) {
  int advance = 0;  // font pixels along the line
  for (char c : Characters(text)) {
    const Glyph& glyph = GlyphFor(c);
    for (int row = 0; row < 7; ++row) {
      for (int col = 0; col < 5; ++col) {
        if (glyph.rows[row][col] != '#') continue;
        const int along = (advance + col) * scale, down = (row + (glyph.descends ? 2 : 0)) * scale;
        if (upward) {
          FillRect(x + down, y - along - scale + 1, x + down + scale - 1, y - along, colour);
        } else {
          FillRect(x + along, y + down, x + along + scale - 1, y + down + scale - 1, colour);
        }
      }
    }
    advance += kGlyphAdvance;
  }
}

// Where the parts of the diagram go, in pixels.
struct Layout {
  int scale = 1;         // size in pixels of a font pixel
  int title_scale = 1;   // the same for the title
  int x0 = 0, x1 = 0;    // columns of the left and right frame of both panels
  int y0 = 0, y1 = 0;    // rows of the top and bottom frame of the diagram
  int hy0 = 0, hy1 = 0;  // rows of the top and bottom frame of the histogram

  // The column of probability `p` and the row of share `q` in the diagram.
  double X(double p) const { return x0 + p * (x1 - x0); }
  double Y(double q) const { return y1 - q * (y1 - y0); }
  // Pixel height of a line of text.
  int line() const { return kLineHeight * scale; }
};

// Lays out a square diagram over a histogram a quarter as high, with room for the title
// (and a legend `legend_h` pixels high unless 0) above, tick labels and axis names around,
// centred in the image.
Layout ComputeLayout(const ReliabilityPlot& plot, int width, int height, int legend_h) {
  Layout l;
  l.scale = std::max(1, std::min(width, height) / 400);
  l.title_scale = TextWidth(plot.title, l.scale + 1) <= width - 8 * l.scale ? l.scale + 1 : l.scale;
  const int s = l.scale;
  const int top =
      4 * s + kLineHeight * l.title_scale + 5 * s + (legend_h > 0 ? legend_h + 3 * s : 0);
  // Left of the frame: axis name, tick labels up to "0.8" wide, tick marks.
  const int left = 4 * s + l.line() + 4 * s + TextWidth("0.8", s) + 5 * s;
  const int right = 14 * s;
  const int below_diagram = 2 * s + 2 * s + l.line() + 4 * s;    // ticks, labels
  const int below_histogram = below_diagram + l.line() + 4 * s;  // ... and axis name
  const int avail_w = width - left - right;
  const int avail_h = height - top - below_diagram - below_histogram;
  const int side = std::max(10, std::min(avail_w, avail_h * 4 / 5));
  const int histogram = std::max(10, std::min(avail_h - side, side / 4));
  const int spare_w = std::max(0, avail_w - side);
  const int spare_h = std::max(0, avail_h - side - histogram);
  l.x0 = left + spare_w / 2;
  l.x1 = l.x0 + side;
  l.y0 = top + spare_h / 2;
  l.y1 = l.y0 + side;
  l.hy0 = l.y1 + below_diagram;
  l.hy1 = l.hy0 + histogram;
  return l;
}

constexpr const char* kTickLabels[] = {"0", "0.2", "0.4", "0.6", "0.8", "1"};

// Draws the grid, frame, ticks and x tick labels of a panel spanning rows [y0, y1]; with
// `y_ticks` also the y ticks and their labels (the diagram's shares).
void DrawPanel(Canvas& canvas, const Layout& l, int y0, int y1, bool y_ticks) {
  const int s = l.scale;
  for (int i = 1; i < 5; ++i) {
    const int x = static_cast<int>(std::lround(l.X(i / 5.0)));
    canvas.FillRect(x, y0 + 1, x, y1 - 1, kGrid);
    if (!y_ticks) continue;
    const int y = static_cast<int>(std::lround(l.Y(i / 5.0)));
    canvas.FillRect(l.x0 + 1, y, l.x1 - 1, y, kGrid);
  }
  canvas.StrokeRect(l.x0, y0, l.x1, y1, kFrame);
  for (int i = 0; i <= 5; ++i) {
    const std::string_view label = kTickLabels[i];
    const int x = static_cast<int>(std::lround(l.X(i / 5.0)));
    canvas.FillRect(x, y1 + 1, x, y1 + 2 * s, kFrame);
    canvas.Text(x - TextWidth(label, s) / 2, y1 + 4 * s, label, s, kText);
    if (!y_ticks) continue;
    const int y = static_cast<int>(std::lround(l.Y(i / 5.0)));
    canvas.FillRect(l.x0 - 2 * s, y, l.x0 - 1, y, kFrame);
    canvas.Text(l.x0 - 4 * s - TextWidth(label, s), y - 7 * s / 2, label, s, kText);
  }
}

// The share of the series' total weight in each bin (all 0 when the series has no weight).
std::vector<double> WeightShares(const ReliabilitySeries& series) {
  double total = 0;
  for (const ReliabilityBin& bin : series.bins) total += bin.weight;
  std::vector<double> shares;
  for (const ReliabilityBin& bin : series.bins)
    shares.push_back(total > 0 ? bin.weight / total : 0);
  return shares;
}

// Radius of a series point for a bin holding `share` of the weight: the area grows with it.
double PointRadius(const Layout& l, double share) {
  return l.scale * (1.5 + 5.5 * std::sqrt(share));
}

// Draws a series: its non-empty bins as points (mean predicted, observed rate) joined by lines
// in order of mean predicted probability, each point on a white halo so crossings stay legible.
void DrawSeries(Canvas& canvas, const Layout& l, const ReliabilitySeries& series, Rgb colour) {
  const std::vector<double> shares = WeightShares(series);
  std::vector<size_t> order;
  for (size_t i = 0; i < series.bins.size(); ++i) {
    if (series.bins[i].weight > 0) order.push_back(i);
  }
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return series.bins[a].mean_predicted < series.bins[b].mean_predicted;
  });
  auto x = [&](size_t i) { return l.X(series.bins[i].mean_predicted); };
  auto y = [&](size_t i) { return l.Y(series.bins[i].observed_rate); };
  for (size_t k = 1; k < order.size(); ++k) {
    canvas.Line(x(order[k - 1]), y(order[k - 1]), x(order[k]), y(order[k]), 0.75 * l.scale, colour);
  }
  for (size_t i : order) {
    const double radius = PointRadius(l, shares[i]);
    canvas.Disc(x(i), y(i), radius + 0.8 * l.scale, kWhite);
    canvas.Disc(x(i), y(i), radius, colour);
  }
}

// Draws the histogram of the first series' bin weights: bars over each bin's range, heights
// linear in the weight, or logarithmic when the weights span more than a factor 20.
void DrawHistogram(Canvas& canvas, const Layout& l, const ReliabilitySeries& series, Rgb colour) {
  const int s = l.scale;
  DrawPanel(canvas, l, l.hy0, l.hy1, false);
  const std::vector<double> shares = WeightShares(series);
  double most = 0, least = 1;
  for (double share : shares) {
    most = std::max(most, share);
    if (share > 0) least = std::min(least, share);
  }
  const bool log_scale = most > 20 * least;
  const double floor = least / 4;  // the log scale's zero, so the smallest bar still shows
  auto fraction = [&](double share) {
    return log_scale ? std::log(share / floor) / std::log(most / floor) : share / most;
  };
  const int bar_top = l.hy0 + l.line() + 5 * s;  // the caption sits above the bars
  for (size_t i = 0; i < series.bins.size(); ++i) {
    if (shares[i] <= 0) continue;
    const int xa = static_cast<int>(std::lround(l.X(series.bins[i].lower))) + 1;
    const int xb = std::max(xa + 1, static_cast<int>(std::lround(l.X(series.bins[i].upper))) - 1);
    const int top = l.hy1 - static_cast<int>(std::lround(fraction(shares[i]) * (l.hy1 - bar_top)));
    canvas.FillRect(xa, top, xb, l.hy1 - 1, Tint(colour, 0.55));
    canvas.StrokeRect(xa, top, xb, l.hy1, colour);
  }
  canvas.FillRect(l.x0, l.hy1, l.x1, l.hy1, kFrame);  // bars' outlines must not hide the axis
  // The share of the tallest bar marks the top of the scale.
  const std::string most_label = Fixed(100 * most, most >= 0.1 ? 0 : 1) + "%";
  canvas.FillRect(l.x0 - 2 * s, bar_top, l.x0 - 1, bar_top, kFrame);
  canvas.Text(l.x0 - 4 * s - TextWidth(most_label, s), bar_top - 7 * s / 2, most_label, s, kText);
  if (!log_scale) canvas.Text(l.x0 - 4 * s - TextWidth("0", s), l.hy1 - 7 * s / 2, "0", s, kText);
  const std::string caption =
      absl::StrCat("share of weight per bin: ", series.label, log_scale ? " (log scale)" : "");
  canvas.Text(l.x0 + 2 * s, l.hy0 + 2 * s, FitText(caption, l.x1 - l.x0 - 4 * s, s), s, kText);
}

// One line of the legend.
struct LegendEntry {
  std::string label, ece;  // ece empty for the diagonal
  Rgb colour;
  bool point;  // a series (line and point) rather than the diagonal (line only)
};

// The legend: per line a swatch, the label and, aligned in a column, the ECE.
struct Legend {
  std::vector<LegendEntry> entries;
  int scale = 1;
  int label_w = 0;            // pixel width of the longest label
  int width = 0, height = 0;  // of the box, in pixels
};

constexpr int kLegendSwatch = 10;  // font pixels of a swatch's line

// The legend of `plot`: a line per series in its colour, and one for the diagonal; labels are
// cut so that the box is at most `max_width` pixels wide.
Legend MakeLegend(const ReliabilityPlot& plot, int scale, int max_width) {
  Legend legend;
  legend.scale = scale;
  for (size_t i = 0; i < plot.series.size(); ++i) {
    legend.entries.push_back(
        {plot.series[i].label, "ECE " + Fixed(plot.series[i].ece, 3), SeriesColour(i), true});
  }
  legend.entries.push_back({"perfect calibration", "", kDiagonal, false});
  int ece_w = 0;
  for (const LegendEntry& e : legend.entries) ece_w = std::max(ece_w, TextWidth(e.ece, scale));
  const int fixed_w = (3 + kLegendSwatch + 6 + 5 + 3) * scale + ece_w;
  for (LegendEntry& e : legend.entries) {
    e.label = FitText(e.label, max_width - fixed_w, scale);
    legend.label_w = std::max(legend.label_w, TextWidth(e.label, scale));
  }
  const int rows = static_cast<int>(legend.entries.size());
  legend.width = fixed_w + legend.label_w;
  legend.height = (3 + rows * (kLineHeight + 2) - 2 + 3) * scale;
  return legend;
}

// Draws `legend` with the top-left of its box at (x, y).
void DrawLegend(Canvas& canvas, const Legend& legend, int x, int y) {
  const int s = legend.scale, row = (kLineHeight + 2) * s;
  canvas.FillRect(x, y, x + legend.width, y + legend.height, kWhite);
  canvas.StrokeRect(x, y, x + legend.width, y + legend.height, kLegendBorder);
  for (size_t i = 0; i < legend.entries.size(); ++i) {
    const LegendEntry& e = legend.entries[i];
    const int sx = x + 3 * s, tx = sx + (kLegendSwatch + 6) * s;
    const int ty = y + 3 * s + static_cast<int>(i) * row, cy = ty + 7 * s / 2;
    canvas.Line(sx, cy, sx + kLegendSwatch * s, cy, (e.point ? 0.75 : 0.6) * s, e.colour);
    if (e.point) canvas.Disc(sx + kLegendSwatch * s / 2.0, cy, 2.5 * s, e.colour);
    canvas.Text(tx, ty, e.label, s, kText);
    canvas.Text(tx + legend.label_w + 5 * s, ty, e.ece, s, kText);
  }
}

// Whether the pixels [x0, x1] x [y0, y1] hold nothing but background and grid lines.
bool IsBlank(const Canvas& canvas, int x0, int y0, int x1, int y1) {
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const Rgb p = canvas.Pixel(x, y);
      if (p != kWhite && p != kGrid) return false;
    }
  }
  return true;
}

// The top-left of a spot in a corner of the diagram where `legend` covers nothing drawn, with
// a margin: top-left first (where well-calibrated curves never run), then bottom-right,
// top-right, bottom-left. Empty when every corner is taken.
std::optional<std::pair<int, int>> FreeCorner(const Canvas& canvas, const Layout& l,
                                              const Legend& legend) {
  const int inset = 4 * l.scale, margin = l.scale;
  const int left = l.x0 + inset, right = l.x1 - inset - legend.width;
  const int top = l.y0 + inset, bottom = l.y1 - inset - legend.height;
  if (right < left || bottom < top) return std::nullopt;  // the legend does not fit inside
  for (auto [x, y] : {std::pair{left, top}, {right, bottom}, {right, top}, {left, bottom}}) {
    if (IsBlank(canvas, x - margin, y - margin, x + legend.width + margin,
                y + legend.height + margin)) {
      return std::pair{x, y};
    }
  }
  return std::nullopt;
}

// Draws the title centred above, and the axis names: shares left of the diagram (upward),
// probabilities under the histogram.
void DrawLabels(Canvas& canvas, const Layout& l, const std::string& title) {
  const int s = l.scale;
  const std::string fitted = FitText(title, canvas.width() - 8 * s, l.title_scale);
  canvas.Text((canvas.width() - TextWidth(fitted, l.title_scale)) / 2, 4 * s, fitted, l.title_scale,
              kText);
  const std::string_view x_name = "predicted probability", y_name = "observed share";
  canvas.Text((l.x0 + l.x1 - TextWidth(x_name, s)) / 2, l.hy1 + 4 * s + l.line() + 4 * s, x_name, s,
              kText);
  canvas.Text(l.x0 - 4 * s - TextWidth("0.8", s) - 4 * s - l.line(),
              (l.y0 + l.y1 + TextWidth(y_name, s)) / 2, y_name, s, kText, true);
}

// Draws everything but the legend.
void DrawDiagram(Canvas& canvas, const Layout& l, const ReliabilityPlot& plot) {
  DrawPanel(canvas, l, l.y0, l.y1, true);
  canvas.Line(l.X(0), l.Y(0), l.X(1), l.Y(1), 0.6 * l.scale, kDiagonal);
  // The first series is drawn last, on top of the others.
  for (size_t i = plot.series.size(); i-- > 0;) {
    DrawSeries(canvas, l, plot.series[i], SeriesColour(i));
  }
  DrawHistogram(canvas, l, plot.series.front(), SeriesColour(0));
  DrawLabels(canvas, l, plot.title);
}

// Draws the whole diagram: the legend goes in a free corner of the diagram or, when the
// curves leave none, in a band above it (the diagram then shrinks to make room).
Canvas Render(const ReliabilityPlot& plot, int width, int height) {
  Layout l = ComputeLayout(plot, width, height, 0);
  const Legend legend = MakeLegend(plot, l.scale, l.x1 - l.x0 - 8 * l.scale);
  Canvas canvas(width, height);
  DrawDiagram(canvas, l, plot);
  if (auto corner = FreeCorner(canvas, l, legend)) {
    DrawLegend(canvas, legend, corner->first, corner->second);
    return canvas;
  }
  l = ComputeLayout(plot, width, height, legend.height);
  canvas = Canvas(width, height);
  DrawDiagram(canvas, l, plot);
  const int x = std::max(0, std::min(l.x0, width - 1 - 4 * l.scale - legend.width));
  DrawLegend(canvas, legend, x, l.y0 - 3 * l.scale - legend.height);
  return canvas;
}

// OK when `value`, the field `name` of bin `index` of `series`, is finite and within
// [low, high].
absl::Status CheckBinValue(const ReliabilitySeries& series, size_t index, const char* name,
                           double value, double low, double high) {
  if (std::isfinite(value) && value >= low && value <= high) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(
      "reliability plot: series '", series.label, "' bin ", index, ": ", name, " ", value,
      std::isfinite(value) ? absl::StrCat(" is outside [", low, ", ", high, "]")
                           : std::string(" is not finite")));
}

// OK when every bin of `series` holds a range within [0, 1], mean and rate in [0, 1] and a
// finite non-negative weight, and its ECE is finite and non-negative.
absl::Status CheckSeries(const ReliabilitySeries& series) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (series.bins.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("reliability plot: series '", series.label, "' has no bins"));
  }
  for (size_t i = 0; i < series.bins.size(); ++i) {
    const ReliabilityBin& b = series.bins[i];
    const struct {
      const char* name;
      double value, high;
    } fields[] = {{"lower", b.lower, 1},
                  {"upper", b.upper, 1},
                  {"mean_predicted", b.mean_predicted, 1},
                  {"observed_rate", b.observed_rate, 1},
                  {"weight", b.weight, kInf}};
    for (const auto& f : fields) {
      if (absl::Status st = CheckBinValue(series, i, f.name, f.value, 0, f.high); !st.ok()) {
        return st;
      }
    }
    if (b.lower > b.upper) {
      return absl::InvalidArgumentError(absl::StrCat("reliability plot: series '", series.label,
                                                     "' bin ", i, ": lower ", b.lower,
                                                     " is above upper ", b.upper));
    }
  }
  if (!std::isfinite(series.ece) || series.ece < 0) {
    return absl::InvalidArgumentError(absl::StrCat("reliability plot: series '", series.label,
                                                   "': ece ", series.ece,
                                                   " is not a finite non-negative number"));
  }
  return absl::OkStatus();
}

// OK when the plot has something to draw, every series is valid and the size is sensible.
absl::Status CheckPlot(const ReliabilityPlot& plot, int width, int height) {
  if (width < kMinSide || height < kMinSide || width > kMaxSide || height > kMaxSide) {
    return absl::InvalidArgumentError(absl::StrCat("reliability plot: image size ", width, "x",
                                                   height, " outside ", kMinSide, "..", kMaxSide));
  }
  if (plot.series.empty()) {
    return absl::InvalidArgumentError("reliability plot: empty plot (no series)");
  }
  bool any_weight = false;
  for (const ReliabilitySeries& series : plot.series) {
    if (absl::Status st = CheckSeries(series); !st.ok()) return st;
    for (const ReliabilityBin& bin : series.bins) any_weight |= bin.weight > 0;
  }
  if (!any_weight) {
    return absl::InvalidArgumentError("reliability plot: empty plot (no bin has any weight)");
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status WriteReliabilityPng(const ReliabilityPlot& plot, const std::string& path, int width,
                                 int height) {
  if (absl::Status st = CheckPlot(plot, width, height); !st.ok()) return st;
  const Canvas canvas = Render(plot, width, height);
  png_image png;
  std::memset(&png, 0, sizeof(png));
  png.version = PNG_IMAGE_VERSION;
  png.width = static_cast<png_uint_32>(canvas.width());
  png.height = static_cast<png_uint_32>(canvas.height());
  png.format = PNG_FORMAT_RGB;
  if (!png_image_write_to_file(&png, path.c_str(), 0, canvas.rgb().data(), 0, nullptr)) {
    const std::string why = png.message;
    png_image_free(&png);
    return absl::InternalError(
        absl::StrCat("cannot write reliability diagram '", path, "': ", why));
  }
  return absl::OkStatus();
}

}  // namespace roar::common
