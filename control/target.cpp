// Target densities: a raw shape on the grid (built-in formula, image or text), then the same
// post-processing for every spec (smooth, mask, floor, normalise).
#include <swarm/control/target.hpp>

#include <swarm/control/blur.hpp>

#include <swarm/common/array_file.hpp>
#include <swarm/common/files.hpp>
#include <swarm/common/stop.hpp>

#include <stb_image.h>
#include <stb_truetype.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <memory>
#include <numbers>
#include <numeric>
#include <sstream>

namespace swarm::control {

namespace {

constexpr int kMaxImageSidePx = 16384;
// Decoding takes ~8 bytes a pixel (RGBA + luminance); formats such as TGA "decode" a header alone as
// zeros, so a 27-byte file could claim 16384 x 13312 px and cost 1.7 GB (found by png_target_fuzz).
constexpr long long kMaxImagePixels = 64LL * 1024 * 1024;
constexpr int kMaxWordCodepoints = 256;
constexpr double kTextPixelHeight = 256.0;  // raster size of the word before resampling
constexpr double kTextMarginFraction = 0.08;  // of each arena side, left free around the word

// ---- built-in shapes, defined on the unit square (u, v) = (x / W, y / H) ----------------

double gaussianBump(double u, double v, double cu, double cv, double std) {
  const double du = u - cu, dv = v - cv;
  return std::exp(-0.5 * (du * du + dv * dv) / (std * std));
}

struct BuiltinShape {
  const char* name;
  std::function<double(double, double)> value;  // unnormalised, >= 0
};

const std::vector<BuiltinShape>& builtinShapes() {
  static const std::vector<BuiltinShape> shapes = {
      {"uniform", [](double, double) { return 1.0; }},
      {"two-blobs",
       [](double u, double v) {
         return gaussianBump(u, v, 0.3, 0.3, 0.1) + gaussianBump(u, v, 0.7, 0.7, 0.1);
       }},
      {"three-blobs",
       [](double u, double v) {
         return gaussianBump(u, v, 0.25, 0.3, 0.08) + gaussianBump(u, v, 0.75, 0.3, 0.08) +
                gaussianBump(u, v, 0.5, 0.75, 0.08);
       }},
      {"ring",
       [](double u, double v) {
         const double r = std::hypot(u - 0.5, v - 0.5) - 0.3;
         return std::exp(-0.5 * r * r / (0.05 * 0.05));
       }},
      {"corner", [](double u, double v) { return gaussianBump(u, v, 0.0, 0.0, 0.25); }},
      {"stripe",
       [](double u, double) { return std::exp(-0.5 * (u - 0.5) * (u - 0.5) / (0.08 * 0.08)); }},
      // Bands along the left / right fifth of the arena (start and goal of an obstacle crossing).
      {"left", [](double u, double) { return u < 0.2 ? 1.0 : 0.0; }},
      {"right", [](double u, double) { return u > 0.8 ? 1.0 : 0.0; }},
  };
  return shapes;
}

std::string knownSpecsText() {
  std::string text;
  for (const auto& name : builtinTargetNames()) text += name + ", ";
  return text + "cosine:KX,KY,AMP, image:PATH, npy:PATH, csv:PATH, text:WORD";
}

GridField sampleShape(const Grid& grid, const std::function<double(double, double)>& value) {
  GridField raw(grid.ny, grid.nx);
  for (int iy = 0; iy < grid.ny; ++iy) {
    if ((iy & 63) == 0) throwIfStopRequested("building the target");  // a 4096^2 grid takes a second or more
    for (int ix = 0; ix < grid.nx; ++ix)
      raw(iy, ix) = value(grid.cellCenterX(ix) / grid.width_m, grid.cellCenterY(iy) / grid.height_m);
  }
  return raw;
}

// cosine:KX,KY,AMP -> 1 + AMP cos(KX pi x / W) cos(KY pi y / H): one Neumann eigenmode of the
// Laplacian on the arena (zero normal derivative at the walls for integer KX, KY).
GridField makeCosine(const std::string& what, const std::string& args, const Grid& grid) {
  const auto fail = [&](const std::string& why) {
    return InputError(what + ": " + why +
                      " (expected cosine:KX,KY,AMP with integers KX, KY >= 0, not both 0, "
                      "and 0 < AMP < 1)");
  };
  std::vector<std::string> fields;
  std::stringstream stream(args);
  for (std::string field; std::getline(stream, field, ',');) fields.push_back(field);
  if (fields.size() != 3 || args.empty() || args.back() == ',')
    throw fail("need exactly three comma-separated values");
  const auto parseNumber = [&](const std::string& text, const char* name) {
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(value))
      throw fail(std::string(name) + " = '" + text + "' is not a number");
    return value;
  };
  const double kx = parseNumber(fields[0], "KX");
  const double ky = parseNumber(fields[1], "KY");
  const double amp = parseNumber(fields[2], "AMP");
  for (const double k : {kx, ky})
    if (k < 0.0 || k != std::floor(k) || k > 1e6) throw fail("wave numbers must be integers >= 0");
  if (kx == 0.0 && ky == 0.0) throw fail("KX = KY = 0 is the uniform density");
  if (!(amp > 0.0 && amp < 1.0)) throw fail("AMP must lie in (0, 1) to keep the density > 0");
  return sampleShape(grid, [=](double u, double v) {
    return 1.0 + amp * std::cos(kx * std::numbers::pi * u) * std::cos(ky * std::numbers::pi * v);
  });
}

// ---- resampling a raster onto the grid ------------------------------------------------

// For each destination cell along one axis, the source pixels it reads and their weights.
// Source pixel p covers [origin + p * m_per_px, origin + (p + 1) * m_per_px) in metres; pixels
// beyond the raster read as 0. A cell at least one pixel wide averages the pixels it overlaps
// (area resampling, so downsizing does not alias); a narrower cell interpolates linearly
// between the two nearest pixel centres (bilinear, so upsizing is not blocky).
struct AxisTaps {
  std::vector<int> first;                    // per destination cell
  std::vector<std::vector<double>> weights;  // per destination cell, pixels first, first+1, ...
};

AxisTaps makeAxisTaps(int src_px, int dst_cells, double cell_m, double origin_m,
                      double m_per_px) {
  AxisTaps taps;
  taps.first.resize(static_cast<std::size_t>(dst_cells));
  taps.weights.resize(static_cast<std::size_t>(dst_cells));
  const double footprint_px = cell_m / m_per_px;
  for (int c = 0; c < dst_cells; ++c) {
    auto& w = taps.weights[static_cast<std::size_t>(c)];
    int& first = taps.first[static_cast<std::size_t>(c)];
    const double lo_px = (c * cell_m - origin_m) / m_per_px;
    const double hi_px = lo_px + footprint_px;
    if (footprint_px >= 1.0) {
      first = std::max(0, static_cast<int>(std::floor(lo_px)));
      const int last = std::min(src_px - 1, static_cast<int>(std::ceil(hi_px)) - 1);
      for (int p = first; p <= last; ++p) {
        const double overlap = std::min(hi_px, p + 1.0) - std::max(lo_px, static_cast<double>(p));
        w.push_back(std::max(0.0, overlap) / footprint_px);
      }
    } else {
      const double centre = 0.5 * (lo_px + hi_px) - 0.5;  // in pixel-centre coordinates
      if (centre < -0.5 || centre > src_px - 0.5) {
        first = 0;  // outside the raster: reads nothing
        continue;
      }
      const double u = std::clamp(centre, 0.0, static_cast<double>(src_px - 1));
      first = std::min(static_cast<int>(u), std::max(0, src_px - 2));
      const double t = u - first;
      w.push_back(1.0 - t);
      if (src_px > 1) w.push_back(t);
    }
  }
  return taps;
}

// Where a raster (row 0 = top) lies in the arena: the rectangle
// [left, left + w * m_per_px_x] x [top - h * m_per_px_y, top].
struct RasterPlacement {
  double left_m = 0.0, top_m = 0.0, m_per_px_x = 1.0, m_per_px_y = 1.0;
};

GridField resampleRaster(const std::vector<float>& luminance, int w_px, int h_px,
                         const RasterPlacement& at, const Grid& grid) {
  const AxisTaps taps_x = makeAxisTaps(w_px, grid.nx, grid.dx(), at.left_m, at.m_per_px_x);
  // Rows are counted from the top of the arena, so image row 0 lands at the largest y.
  const AxisTaps taps_y =
      makeAxisTaps(h_px, grid.ny, grid.dy(), grid.height_m - at.top_m, at.m_per_px_y);
  Eigen::MatrixXd rows(h_px, grid.nx);  // x resampled first, one pass over the pixels
  for (int r = 0; r < h_px; ++r) {
    if ((r & 63) == 0) throwIfStopRequested("building the target");
    const float* line = luminance.data() + static_cast<std::size_t>(r) * w_px;
    for (int ix = 0; ix < grid.nx; ++ix) {
      double sum = 0.0;
      const auto& wx = taps_x.weights[static_cast<std::size_t>(ix)];
      for (std::size_t k = 0; k < wx.size(); ++k) sum += wx[k] * line[taps_x.first[ix] + k];
      rows(r, ix) = sum;
    }
  }
  GridField raw = GridField::Zero(grid.ny, grid.nx);
  for (int c = 0; c < grid.ny; ++c) {
    const int iy = grid.ny - 1 - c;  // c counts from the top
    const auto& wy = taps_y.weights[static_cast<std::size_t>(c)];
    for (std::size_t k = 0; k < wy.size(); ++k)
      raw.row(iy) += wy[k] * rows.row(taps_y.first[static_cast<std::size_t>(c)] +
                                      static_cast<Eigen::Index>(k));
  }
  return raw;
}

// Image and font files are read whole, but never more than this (a 16k x 16k RGBA PNG is ~1 GB
// decoded, far beyond any target; an image file of 256 MB is a mistake).
constexpr std::uintmax_t kMaxTargetFileBytes = 256u << 20;

std::string readFileBytes(const std::string& path, const std::string& what) {
  std::string bytes = readRegularFileOrThrow(path, what + ": file", kMaxTargetFileBytes);
  if (bytes.empty()) throw InputError(what + ": file '" + path + "' is empty (zero size)");
  return bytes;
}

// What an image file says of itself, from its header alone (nothing is decoded or read whole, so a
// huge or bogus file costs no memory): a regular file of at most kMaxTargetFileBytes, not PGM/PPM, a
// format stb_image reads, sides and pixel count within bounds.
struct ImageHeader {
  int w = 0, h = 0, channels = 0;
  bool sixteen_bit = false;
};

ImageHeader readImageHeader(const std::string& what, const std::string& path) {
  std::uintmax_t size = 0;
  const FileRead file = inspectRegularFile(path, kMaxTargetFileBytes, &size);
  if (!file.ok()) throw InputError(what + ": file '" + path + "' " + file.problem(kMaxTargetFileBytes));
  if (size == 0) throw InputError(what + ": file '" + path + "' is empty (zero size)");
  const std::unique_ptr<std::FILE, decltype(&std::fclose)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw InputError(what + ": file '" + path + "' cannot be opened: " + std::strerror(errno));
  // stb_image 2.27's PNM reader is unsafe (found by png_target_fuzz): a 16-bit file overflows its buffer,
  // and header numbers overflow int. Refuse PGM/PPM before stb_image sees them.
  char magic[2] = {};
  if (std::fread(magic, 1, 2, f.get()) == 2 && magic[0] == 'P' && (magic[1] == '5' || magic[1] == '6'))
    throw InputError(what + ": '" + path + "' is a PGM/PPM file, which cannot be read safely; convert it to PNG");
  std::rewind(f.get());
  ImageHeader header;
  if (!stbi_info_from_file(f.get(), &header.w, &header.h, &header.channels))
    throw InputError(what + ": '" + path + "' is not a readable image (corrupt or unsupported: " +
                     stbi_failure_reason() + ")");
  header.sixteen_bit = stbi_is_16_bit_from_file(f.get()) != 0;
  const int w = header.w, h = header.h;
  if (w <= 0 || h <= 0)
    throw InputError(what + ": '" + path + "' has zero size (" + std::to_string(w) + " x " + std::to_string(h) + " px)");
  if (w > kMaxImageSidePx || h > kMaxImageSidePx)
    throw InputError(what + ": '" + path + "' is " + std::to_string(w) + " x " + std::to_string(h) +
                     " px, larger than " + std::to_string(kMaxImageSidePx) + " px on a side");
  if (static_cast<long long>(w) * h > kMaxImagePixels)
    throw InputError(what + ": '" + path + "' is " + std::to_string(w) + " x " + std::to_string(h) +
                     " px, more than " + std::to_string(kMaxImagePixels / (1024 * 1024)) + " Mpx (" +
                     std::to_string(kMaxImagePixels) + " pixels)");
  return header;
}

// Rec. 709 luma of (gamma-encoded) RGBA pixels with `max` full scale, times alpha, in [0, 1].
template <class Channel>
void fillLuminance(const Channel* rgba, std::size_t pixels, float max, std::vector<float>& luminance) {
  luminance.resize(pixels);
  for (std::size_t p = 0; p < pixels; ++p) {
    const Channel* c = rgba + 4 * p;
    const float luma = 0.2126f * c[0] + 0.7152f * c[1] + 0.0722f * c[2];
    luminance[p] = luma * (c[3] / max) / max;  // transparent counts as black
  }
}

}  // namespace

LuminanceImage readImageLuminance(const std::string& what, const std::string& path) {
  const ImageHeader header = readImageHeader(what, path);
  const std::string bytes = readFileBytes(path, what);
  const auto* data = reinterpret_cast<const stbi_uc*>(bytes.data());
  const int size = static_cast<int>(std::min<std::size_t>(bytes.size(), INT32_MAX));
  int w = 0, h = 0, channels = 0;
  if (!stbi_info_from_memory(data, size, &w, &h, &channels) || w != header.w || h != header.h ||
      (bytes[0] == 'P' && (bytes[1] == '5' || bytes[1] == '6')))
    throw InputError(what + ": '" + path + "' changed while it was read");
  LuminanceImage image;
  if (header.sixteen_bit) {  // 8 bits would round a dim 16-bit image to black
    using PixelPtr = std::unique_ptr<stbi_us, decltype(&stbi_image_free)>;
    PixelPtr pixels(stbi_load_16_from_memory(data, size, &w, &h, &channels, 4), &stbi_image_free);
    if (!pixels)
      throw InputError(what + ": '" + path + "' could not be decoded (corrupt: " + stbi_failure_reason() + ")");
    fillLuminance(pixels.get(), static_cast<std::size_t>(w) * h, 65535.0f, image.luminance);
  } else {
    using PixelPtr = std::unique_ptr<stbi_uc, decltype(&stbi_image_free)>;
    PixelPtr pixels(stbi_load_from_memory(data, size, &w, &h, &channels, 4), &stbi_image_free);
    if (!pixels)
      throw InputError(what + ": '" + path + "' could not be decoded (corrupt: " + stbi_failure_reason() + ")");
    fillLuminance(pixels.get(), static_cast<std::size_t>(w) * h, 255.0f, image.luminance);
  }
  image.width_px = w;
  image.height_px = h;
  return image;
}

namespace {

// image:PATH -> the luminance of the pixels (16-bit images at their full depth), stretched over the
// arena, top row at the top.
GridField makeImage(const std::string& what, const std::string& path, const Grid& grid) {
  const LuminanceImage image = readImageLuminance(what, path);
  const float brightest = *std::max_element(image.luminance.begin(), image.luminance.end());
  if (brightest <= 0.0f)
    throw InputError(what + ": '" + path +
                     "' is all black (or fully transparent): no bright pixels to become mass");
  // Stretched over the whole arena: the pixels need not be square in metres.
  const int w = image.width_px, h = image.height_px;
  return resampleRaster(image.luminance, w, h,
                        {0.0, grid.height_m, grid.width_m / w, grid.height_m / h}, grid);
}

// npy:PATH / csv:PATH -> a 2-D array of densities (>= 0), row 0 = the smallest y (as fields/*.npy).
// An array of the grid's shape is taken cell for cell; any other shape is stretched over the arena
// like an image.
GridField makeArray(const std::string& what, const std::string& path, bool npy, const Grid& grid) {
  const GridField raw = readArrayFile(path, what, npy ? ArrayFormat::Npy : ArrayFormat::Csv);
  for (Eigen::Index r = 0; r < raw.rows(); ++r)
    for (Eigen::Index c = 0; c < raw.cols(); ++c)
      if (raw(r, c) < 0.0)
        throw InputError(what + ": row " + std::to_string(r) + ", column " + std::to_string(c) + " is negative (" +
                         std::to_string(raw(r, c)) + "); a density is >= 0");
  if (!(raw.sum() > 0.0)) throw InputError(what + ": the array has no mass (every value is 0)");
  if (raw.rows() == grid.ny && raw.cols() == grid.nx) return raw;
  if (raw.rows() > kMaxImageSidePx || raw.cols() > kMaxImageSidePx)
    throw InputError(what + ": the array is " + std::to_string(raw.rows()) + " x " + std::to_string(raw.cols()) +
                     ", larger than " + std::to_string(kMaxImageSidePx) + " on a side");
  const int w = static_cast<int>(raw.cols()), h = static_cast<int>(raw.rows());
  const double peak = raw.maxCoeff();
  std::vector<float> top_first(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (int r = 0; r < h; ++r)  // the raster's row 0 is the top: the array's last row
    for (int c = 0; c < w; ++c)
      top_first[static_cast<std::size_t>(r) * w + c] = static_cast<float>(raw(h - 1 - r, c) / peak);
  return resampleRaster(top_first, w, h, {0.0, grid.height_m, grid.width_m / w, grid.height_m / h}, grid);
}

// Minimal UTF-8 decoder (invalid bytes become U+FFFD, which the font will not draw).
std::vector<int> decodeUtf8(const std::string& text) {
  std::vector<int> codepoints;
  for (std::size_t i = 0; i < text.size();) {
    const auto byte = static_cast<unsigned char>(text[i]);
    const int length = byte < 0x80 ? 1 : (byte >> 5) == 0x6 ? 2 : (byte >> 4) == 0xE ? 3
                       : (byte >> 3) == 0x1E ? 4 : 0;
    if (length == 0 || i + length > text.size()) {
      codepoints.push_back(0xFFFD);
      ++i;
      continue;
    }
    int cp = length == 1 ? byte : byte & (0x7F >> length);
    for (int k = 1; k < length; ++k) cp = (cp << 6) | (static_cast<unsigned char>(text[i + k]) & 0x3F);
    codepoints.push_back(cp);
    i += static_cast<std::size_t>(length);
  }
  return codepoints;
}

// 'c' for a printable character, U+XXXX otherwise (U+FFFD stands for invalid UTF-8).
std::string describeCodepoint(int cp) {
  char text[16];
  if (cp >= 0x20 && cp < 0x7F) std::snprintf(text, sizeof text, "'%c'", static_cast<char>(cp));
  else std::snprintf(text, sizeof text, "U+%04X", static_cast<unsigned>(cp));
  return text;
}

// text:WORD -> the word rasterised with stb_truetype, its ink box fitted (aspect kept) inside
// the arena less a margin, and centred.
std::vector<int> checkWord(const std::string& what, const std::string& word) {
  if (word.empty()) throw InputError(what + ": the word is empty (text:WORD)");
  std::vector<int> codepoints = decodeUtf8(word);
  if (codepoints.size() > static_cast<std::size_t>(kMaxWordCodepoints))
    throw InputError(what + ": the word has " + std::to_string(codepoints.size()) +
                     " characters, at most " + std::to_string(kMaxWordCodepoints) + " allowed");
  return codepoints;
}

GridField makeText(const std::string& what, const std::string& word, const Grid& grid,
                   const TargetOptions& options) {
  const std::vector<int> codepoints = checkWord(what, word);
  const std::string font_path = options.font_path.empty() ? defaultFontPath() : options.font_path;
  const std::string font_bytes = readFileBytes(font_path, what + " font");
  const auto* font_data = reinterpret_cast<const unsigned char*>(font_bytes.data());
  stbtt_fontinfo font;
  const int offset = stbtt_GetFontOffsetForIndex(font_data, 0);
  if (offset < 0 || !stbtt_InitFont(&font, font_data, offset))
    throw InputError(what + ": '" + font_path + "' is not a readable TrueType font");

  const float scale = stbtt_ScaleForPixelHeight(&font, static_cast<float>(kTextPixelHeight));
  int ascent = 0, descent = 0, line_gap = 0;
  stbtt_GetFontVMetrics(&font, &ascent, &descent, &line_gap);
  const int baseline = static_cast<int>(std::ceil(ascent * scale));
  const int canvas_h = baseline + static_cast<int>(std::ceil(-descent * scale)) + 2;

  // First pass: pen positions and the canvas width; glyphs without a bitmap are skipped.
  struct Placed {
    int glyph, left_px, top_px, w_px, h_px;
  };
  std::vector<Placed> placed;
  std::string missing;  // characters the font lacks, for the warning
  double pen = 0.0;
  int canvas_w = 1;
  for (std::size_t k = 0; k < codepoints.size(); ++k) {
    const int glyph = stbtt_FindGlyphIndex(&font, codepoints[k]);
    if (glyph == 0) missing += (missing.empty() ? "" : ", ") + describeCodepoint(codepoints[k]);
    int advance = 0, lsb = 0;
    stbtt_GetGlyphHMetrics(&font, glyph, &advance, &lsb);
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    stbtt_GetGlyphBitmapBox(&font, glyph, scale, scale, &x0, &y0, &x1, &y1);
    if (glyph != 0 && x1 > x0 && y1 > y0) {
      const int left = static_cast<int>(std::lround(pen)) + x0 + 1;
      placed.push_back({glyph, left, baseline + y0 + 1, x1 - x0, y1 - y0});
      canvas_w = std::max(canvas_w, left + (x1 - x0) + 1);
    }
    pen += advance * scale;
    if (k + 1 < codepoints.size())
      pen += scale * stbtt_GetGlyphKernAdvance(&font, glyph,
                                               stbtt_FindGlyphIndex(&font, codepoints[k + 1]));
  }
  if (placed.empty())
    throw InputError(what + ": no character of '" + word + "' has a drawable glyph in '" +
                     font_path + "'");
  if (!missing.empty() && options.warnings != nullptr)
    options.warnings->push_back(what + ": characters without a glyph in '" + font_path + "' are left out: " + missing);

  // Second pass: rasterise, keeping the brighter value where glyphs overlap.
  std::vector<float> canvas(static_cast<std::size_t>(canvas_w) * canvas_h, 0.0f);
  std::vector<unsigned char> bitmap;
  int ink_left = canvas_w, ink_right = -1, ink_top = canvas_h, ink_bottom = -1;
  for (const Placed& g : placed) {
    bitmap.assign(static_cast<std::size_t>(g.w_px) * g.h_px, 0);
    stbtt_MakeGlyphBitmap(&font, bitmap.data(), g.w_px, g.h_px, g.w_px, scale, scale, g.glyph);
    for (int r = 0; r < g.h_px; ++r)
      for (int c = 0; c < g.w_px; ++c) {
        const unsigned char value = bitmap[static_cast<std::size_t>(r) * g.w_px + c];
        const int row = g.top_px + r, col = g.left_px + c;
        if (value == 0 || row < 0 || row >= canvas_h || col < 0 || col >= canvas_w) continue;
        float& cell = canvas[static_cast<std::size_t>(row) * canvas_w + col];
        cell = std::max(cell, value / 255.0f);
        ink_left = std::min(ink_left, col);
        ink_right = std::max(ink_right, col);
        ink_top = std::min(ink_top, row);
        ink_bottom = std::max(ink_bottom, row);
      }
  }
  if (ink_right < 0)
    throw InputError(what + ": the glyphs of '" + word + "' draw no pixels");

  // Fit the ink box into the margin-reduced arena, aspect preserved, centred.
  const double ink_w = ink_right - ink_left + 1.0, ink_h = ink_bottom - ink_top + 1.0;
  const double avail_w = grid.width_m * (1.0 - 2.0 * kTextMarginFraction);
  const double avail_h = grid.height_m * (1.0 - 2.0 * kTextMarginFraction);
  const double m_per_px = std::min(avail_w / ink_w, avail_h / ink_h);
  RasterPlacement at;
  at.m_per_px_x = at.m_per_px_y = m_per_px;
  at.left_m = 0.5 * (grid.width_m - ink_w * m_per_px) - ink_left * m_per_px;
  at.top_m = 0.5 * (grid.height_m + ink_h * m_per_px) + ink_top * m_per_px;
  return resampleRaster(canvas, canvas_w, canvas_h, at, grid);
}

// ---- post-processing ------------------------------------------------------------------

// The raw shape of a spec. check_only: only the checks checkTargetSpec promises, and an empty field.
GridField makeRawShape(const std::string& spec, const Grid& grid, const TargetOptions& options, bool check_only) {
  const std::string what = options.parameter + " '" + spec + "'";
  const auto colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  const std::string argument = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (colon != std::string::npos) {
    if (kind == "cosine") return makeCosine(what, argument, check_only ? Grid{2, 2, 1.0, 1.0} : grid);
    if (kind == "image") {
      if (argument.empty()) throw InputError(what + ": no file given (image:PATH)");
      if (!check_only) return makeImage(what, argument, grid);
      readImageHeader(what, argument);
      return {};
    }
    if (kind == "text") {
      if (!check_only) return makeText(what, argument, grid, options);
      checkWord(what, argument);
      const std::string font_path = options.font_path.empty() ? defaultFontPath() : options.font_path;
      std::uintmax_t size = 0;
      const FileRead font = inspectRegularFile(font_path, kMaxTargetFileBytes, &size);
      if (!font.ok()) throw InputError(what + " font: file '" + font_path + "' " + font.problem(kMaxTargetFileBytes));
      if (size == 0) throw InputError(what + " font: file '" + font_path + "' is empty (zero size)");
      return {};
    }
    if (kind == "npy" || kind == "csv") {
      if (argument.empty()) throw InputError(what + ": no file given (" + kind + ":PATH)");
      // An array has no header to stop at: checking reads and validates it whole.
      GridField array = makeArray(what, argument, kind == "npy", check_only ? Grid{2, 2, 1.0, 1.0} : grid);
      if (check_only) return {};
      return array;
    }
  } else {
    for (const auto& shape : builtinShapes())
      if (spec == shape.name) return check_only ? GridField() : sampleShape(grid, shape.value);
  }
  throw InputError("unknown " + options.parameter + " '" + spec + "': known targets are " + knownSpecsText());
}

}  // namespace

std::vector<std::string> builtinTargetNames() {
  std::vector<std::string> names;
  for (const auto& shape : builtinShapes()) names.emplace_back(shape.name);
  return names;
}

void checkTargetSpec(const std::string& spec, const TargetOptions& options) {
  makeRawShape(spec, Grid{2, 2, 1.0, 1.0}, options, true);
}

std::string defaultFontPath() { return "/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf"; }

namespace {

constexpr double kMinUnscaledShapePeak = 1e-100, kMaxUnscaledShapePeak = 1e100;

// Smooth, mask, floor and normalise a raw shape (>= 0, some mass): the same for every target.
GridField finishTarget(GridField shape, const std::string& what, const Grid& grid, const CellMask& obstacle_mask,
                       const TargetOptions& options) {
  validateGrid(grid);
  if (!std::isfinite(options.smoothing_m) || options.smoothing_m < 0.0)
    throw InputError(what + ": smoothing = " + std::to_string(options.smoothing_m) + " m must be finite and >= 0");
  if (!std::isfinite(options.floor_fraction) || options.floor_fraction < 0.0 || options.floor_fraction >= 1.0)
    throw InputError(what + ": floor_fraction = " + std::to_string(options.floor_fraction) + " must lie in [0, 1)");
  const bool masked = obstacle_mask.size() != 0;
  if (masked && (obstacle_mask.rows() != grid.ny || obstacle_mask.cols() != grid.nx))
    throw InputError(what + ": obstacle mask is " + std::to_string(obstacle_mask.rows()) + " x " +
                     std::to_string(obstacle_mask.cols()) + ", grid is " + std::to_string(grid.ny) + " x " +
                     std::to_string(grid.nx));
  // A shape's scale is arbitrary (an array in any unit): one whose peak is far from 1 is brought to
  // peak 1 first, so that the blur and the mass can neither overflow (cells of 1e308) nor lose it
  // to subnormals (cells of 1e-320). Shapes near 1 (every built-in one) are left bitwise as they are.
  if (const double peak = shape.maxCoeff(); !(peak >= kMinUnscaledShapePeak && peak <= kMaxUnscaledShapePeak))
    shape /= peak;
  if (options.smoothing_m > 0.0) ReflectingBlur(grid, options.smoothing_m).apply(shape, "smoothing the target");
  finishTargetInPlace(grid, obstacle_mask, options.floor_fraction, shape, what.c_str());
  return shape;
}

}  // namespace

void finishTargetInPlace(const Grid& grid, const CellMask& obstacle_mask, double floor_fraction, GridField& shape,
                         const char* what) {
  if (shape.rows() != grid.ny || shape.cols() != grid.nx)
    throw ContractError("finishTargetInPlace: the shape is " + std::to_string(shape.rows()) + " x " +
                        std::to_string(shape.cols()) + ", the grid " + std::to_string(grid.ny) + " x " +
                        std::to_string(grid.nx));
  const bool masked = obstacle_mask.size() != 0;
  if (masked && (obstacle_mask.rows() != grid.ny || obstacle_mask.cols() != grid.nx))
    throw ContractError("finishTargetInPlace: the obstacle mask is " + std::to_string(obstacle_mask.rows()) + " x " +
                        std::to_string(obstacle_mask.cols()) + ", the grid " + std::to_string(grid.ny) + " x " +
                        std::to_string(grid.nx));
  if (masked) shape = (obstacle_mask.array() != 0).select(0.0, shape);  // coefficient-wise: no temporary
  const double shape_mass = integrate(grid, shape);
  if (!(shape_mass > 0.0))
    throw InputError(std::string(what) + ": no mass left after masking (" +
                     (masked && (obstacle_mask.array() != 0).all() ? std::string("every cell is inside an obstacle")
                                                                   : std::string("the whole shape lies inside obstacles")) +
                     ")");
  // p* = f / A + (1 - f) q, q the masked shape at mass 1: exactly mass 1, never below the floor
  // f / A, and exactly the floor in masked cells and wherever the shape is empty.
  const double area = grid.width_m * grid.height_m;
  const double floor = floor_fraction / area;
  shape.array() = floor + (1.0 - floor_fraction) / shape_mass * shape.array();
}

GridField makeTargetDensity(const std::string& spec, const Grid& grid, const CellMask& obstacle_mask,
                            const TargetOptions& options) {
  validateGrid(grid);
  return finishTarget(makeRawShape(spec, grid, options, false), options.parameter + " '" + spec + "'", grid,
                      obstacle_mask, options);
}

GridField makeTargetFromArray(const GridField& raw, const std::string& what, const Grid& grid,
                              const CellMask& obstacle_mask, const TargetOptions& options) {
  validateGrid(grid);
  if (raw.rows() != grid.ny || raw.cols() != grid.nx)
    throw InputError(what + ": the array is " + std::to_string(raw.rows()) + " x " + std::to_string(raw.cols()) +
                     "; the grid needs " + std::to_string(grid.ny) + " x " + std::to_string(grid.nx) +
                     " (rows = y from the smallest, columns = x)");
  for (Eigen::Index r = 0; r < raw.rows(); ++r)
    for (Eigen::Index c = 0; c < raw.cols(); ++c) {
      const double v = raw(r, c);
      const std::string at = "row " + std::to_string(r) + ", column " + std::to_string(c);
      if (!std::isfinite(v)) throw InputError(what + ": " + at + " is not finite");
      if (v < 0.0) throw InputError(what + ": " + at + " is negative (" + std::to_string(v) + "); a density is >= 0");
    }
  if (!(raw.sum() > 0.0)) throw InputError(what + ": the array has no mass (every value is 0)");
  return finishTarget(raw, what, grid, obstacle_mask, options);
}

}  // namespace swarm::control
