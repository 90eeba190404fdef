#include <swarm/control/target.hpp>

#include "alloc_counter.hpp"

#include <stb_image_write.h>

#include <gtest/gtest.h>

#include <algorithm>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>
#include <sstream>
#include <string>
#include <unistd.h>

namespace swarm::control {
namespace {

constexpr double kPi = std::numbers::pi;

// A scratch directory per test binary run, removed at exit.
class TempDir {
 public:
  TempDir() : path_(std::filesystem::temp_directory_path() /
                    ("swarm_target_test_" + std::to_string(::getpid()))) {
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

const TempDir& tempDir() {
  static const TempDir dir;
  return dir;
}

// RGB image, pixel(x, y_from_top) -> {r, g, b}.
template <class Pixel>
std::string writePng(const std::string& name, int w, int h, Pixel pixel) {
  std::vector<unsigned char> rgb(static_cast<std::size_t>(3 * w * h));
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const auto [R, G, B] = pixel(c, r);
      unsigned char* p = &rgb[static_cast<std::size_t>(3 * (r * w + c))];
      p[0] = R, p[1] = G, p[2] = B;
    }
  const std::string path = tempDir().file(name);
  EXPECT_NE(stbi_write_png(path.c_str(), w, h, 3, rgb.data(), 3 * w), 0);
  return path;
}

std::string writeBytes(const std::string& name, const std::string& bytes) {
  const std::string path = tempDir().file(name);
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

struct Rgb {
  unsigned char r, g, b;
};

std::string brightTopRowImage() {
  return writePng("top.png", 8, 4, [](int, int row) { return row == 0 ? Rgb{255, 255, 255} : Rgb{0, 0, 0}; });
}

// The error message of makeTargetDensity, or "" if it did not throw InputError.
std::string errorOf(const std::string& spec, const Grid& g = Grid{32, 32, 1.0, 1.0},
                    const CellMask& mask = CellMask(), TargetOptions options = TargetOptions()) {
  try {
    makeTargetDensity(spec, g, mask, options);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

void expectError(const std::string& spec, const std::string& fragment,
                 const CellMask& mask = CellMask(), const TargetOptions& options = TargetOptions(),
                 const Grid& g = Grid{32, 32, 1.0, 1.0}) {
  const std::string message = errorOf(spec, g, mask, options);
  EXPECT_NE(message.find(fragment), std::string::npos)
      << "spec '" << spec << "': message '" << message << "' lacks '" << fragment << "'";
}

TEST(TargetTest, EverySpecIsNormalisedFlooredAndMasked) {
  const Grid g{48, 30, 1.6, 1.0};  // non-square
  CellMask mask = CellMask::Zero(g.ny, g.nx);
  mask.block(10, 20, 6, 8).setOnes();  // an obstacle mid-arena
  TargetOptions options;
  options.floor_fraction = 0.02;
  const double floor = options.floor_fraction / (g.width_m * g.height_m);
  std::vector<std::string> specs = builtinTargetNames();
  specs.push_back("cosine:2,1,0.5");
  specs.push_back("image:" + brightTopRowImage());
  specs.push_back("text:Hi");
  for (const std::string& spec : specs) {
    SCOPED_TRACE(spec);
    const GridField p = makeTargetDensity(spec, g, mask, options);
    ASSERT_EQ(p.rows(), g.ny);
    ASSERT_EQ(p.cols(), g.nx);
    EXPECT_TRUE(p.allFinite());
    EXPECT_NEAR(integrate(g, p), 1.0, 1e-12);
    EXPECT_GE(p.minCoeff(), floor * (1.0 - 1e-12));
    for (int iy = 0; iy < g.ny; ++iy)
      for (int ix = 0; ix < g.nx; ++ix)
        if (mask(iy, ix) != 0) {
          EXPECT_NEAR(p(iy, ix), floor, 1e-15 * floor);
        }
    if (spec != "uniform") {
      EXPECT_GT(p.maxCoeff(), 1.3 / (g.width_m * g.height_m));  // not flat
    }
  }
}

// The in-place finish of a schedule's per-period target: the same density as makeTargetFromArray
// (bitwise), the floor exactly f / A in masked and empty cells, and no allocation.
TEST(TargetTest, FinishInPlaceIsTheArrayTargetsProcessingWithoutAllocating) {
  const Grid grid{16, 8, 2.0, 1.0};
  CellMask mask = CellMask::Zero(grid.ny, grid.nx);
  mask.block(2, 3, 2, 2).setOnes();
  GridField shape = grid.zeros();
  for (int iy = 0; iy < grid.ny; ++iy)
    for (int ix = 0; ix < grid.nx; ++ix) shape(iy, ix) = ix < 8 ? std::exp(-0.3 * (ix + iy)) : 0.0;
  TargetOptions options;
  options.smoothing_m = 0.0;
  options.floor_fraction = 0.05;
  const GridField reference = makeTargetFromArray(shape, "test", grid, mask, options);
  GridField p = shape;
  EXPECT_EQ(swarm::test::countAllocations([&] { finishTargetInPlace(grid, mask, 0.05, p, "a schedule's target"); }), 0u);
  EXPECT_EQ(p, reference);
  EXPECT_NEAR(integrate(grid, p), 1.0, 1e-12);
  const double floor = 0.05 / 2.0;
  EXPECT_EQ(p(2, 3), floor) << "a masked cell";
  EXPECT_EQ(p(0, 12), floor) << "an empty cell";
  GridField wrong = GridField::Ones(3, 3);
  EXPECT_THROW(finishTargetInPlace(grid, mask, 0.05, wrong), ContractError);
  GridField inside = grid.zeros();
  inside(2, 3) = 1.0;  // all its mass inside the obstacle
  try {
    finishTargetInPlace(grid, mask, 0.05, inside, "target schedule x");
    FAIL() << "a shape with no mass outside the obstacles was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("target schedule x: no mass left after masking"), std::string::npos) << e.what();
  }
}

TEST(TargetTest, BuiltinNamesAreListed) {
  const auto names = builtinTargetNames();
  for (const char* name : {"uniform", "two-blobs", "ring", "three-blobs", "corner", "stripe"})
    EXPECT_NE(std::find(names.begin(), names.end(), name), names.end()) << name;
}

TEST(TargetTest, ShapesPutMassWhereTheirNamesSay) {
  const Grid g{64, 64, 1.0, 1.0};
  const auto at = [&](const GridField& p, double x, double y) {
    return p(static_cast<int>(y / g.dy()), static_cast<int>(x / g.dx()));
  };
  const GridField blobs = makeTargetDensity("two-blobs", g, CellMask(), TargetOptions());
  EXPECT_GT(at(blobs, 0.3, 0.3), 5.0 * at(blobs, 0.7, 0.3));
  EXPECT_GT(at(blobs, 0.7, 0.7), 5.0 * at(blobs, 0.3, 0.7));
  const GridField ring = makeTargetDensity("ring", g, CellMask(), TargetOptions());
  EXPECT_GT(at(ring, 0.8, 0.5), 5.0 * at(ring, 0.5, 0.5));
  const GridField corner = makeTargetDensity("corner", g, CellMask(), TargetOptions());
  EXPECT_GT(at(corner, 0.05, 0.05), 5.0 * at(corner, 0.9, 0.9));
  const GridField uniform = makeTargetDensity("uniform", g, CellMask(), TargetOptions());
  EXPECT_NEAR(uniform.maxCoeff() - uniform.minCoeff(), 0.0, 1e-12);  // reflecting blur keeps it flat
}

TEST(TargetTest, LeftAndRightBandsHoldTheirFifthOfTheArena) {
  const Grid g{50, 20, 2.0, 1.0};
  TargetOptions sharp;
  sharp.smoothing_m = 0.0;
  for (const char* name : {"left", "right"}) {
    const GridField p = makeTargetDensity(name, g, CellMask(), sharp);
    const bool left = std::string(name) == "left";
    double inside = 0.0;
    for (int iy = 0; iy < g.ny; ++iy)
      for (int ix = 0; ix < g.nx; ++ix) {
        const double u = g.cellCenterX(ix) / g.width_m;
        if (left ? u < 0.2 : u > 0.8) inside += p(iy, ix) * g.cellArea();
      }
    EXPECT_GT(inside, 0.98) << name;  // all but the floor
  }
}

TEST(TargetTest, CosineIsTheNeumannModeWithoutSmoothing) {
  const Grid g{40, 24, 2.0, 1.2};
  const double area = g.width_m * g.height_m;
  for (const double floor_fraction : {0.0, 0.1}) {
    TargetOptions options;
    options.smoothing_m = 0.0;
    options.floor_fraction = floor_fraction;
    const GridField p = makeTargetDensity("cosine:3,2,0.4", g, CellMask(), options);
    for (int iy = 0; iy < g.ny; ++iy)
      for (int ix = 0; ix < g.nx; ++ix) {
        const double mode = std::cos(3 * kPi * g.cellCenterX(ix) / g.width_m) *
                            std::cos(2 * kPi * g.cellCenterY(iy) / g.height_m);
        // floor f mixes in uniform: p = f/A + (1 - f)(1 + AMP mode)/A.
        const double expected = (1.0 + (1.0 - floor_fraction) * 0.4 * mode) / area;
        EXPECT_NEAR(p(iy, ix), expected, 1e-12);
      }
  }
}

TEST(TargetTest, SmoothingSpreadsAPeakAndKeepsMass) {
  const Grid g{64, 64, 1.0, 1.0};
  TargetOptions sharp, smooth;
  sharp.smoothing_m = 0.0;
  smooth.smoothing_m = 0.05;
  const GridField a = makeTargetDensity("ring", g, CellMask(), sharp);
  const GridField b = makeTargetDensity("ring", g, CellMask(), smooth);
  EXPECT_LT(b.maxCoeff(), 0.9 * a.maxCoeff());
  EXPECT_NEAR(integrate(g, b), 1.0, 1e-12);
}

TEST(TargetTest, ImageTopRowIsAtTheTopOfTheArena) {
  const Grid g{16, 16, 1.0, 1.0};
  TargetOptions options;
  options.smoothing_m = 0.0;
  options.floor_fraction = 0.0;
  const GridField p = makeTargetDensity("image:" + brightTopRowImage(), g, CellMask(), options);
  // The bright row is the top quarter of the image. Upsampled bilinearly, it fills the top grid
  // rows (largest y) and fades out by the centre of the second image row (6 cells down).
  EXPECT_GT(p.bottomRows(4).minCoeff(), 0.6 * p.maxCoeff());
  EXPECT_EQ(p.topRows(10).maxCoeff(), 0.0);
}

TEST(TargetTest, ImageLeftColumnIsAtSmallX) {
  const Grid g{20, 10, 2.0, 1.0};
  TargetOptions options;
  options.smoothing_m = 0.0;
  const std::string path = writePng("left.png", 40, 20, [](int col, int) {
    return col < 20 ? Rgb{255, 255, 255} : Rgb{0, 0, 0};
  });
  const GridField p = makeTargetDensity("image:" + path, g, CellMask(), options);
  EXPECT_GT(p.leftCols(10).minCoeff(), 10.0 * p.rightCols(10).maxCoeff());
}

TEST(TargetTest, ImageLuminanceIsRec709) {
  const Grid g{8, 4, 1.0, 1.0};
  TargetOptions options;
  options.smoothing_m = 0.0;
  options.floor_fraction = 0.0;
  const std::string path = writePng("redgreen.png", 16, 4, [](int col, int) {
    return col < 8 ? Rgb{255, 0, 0} : Rgb{0, 255, 0};
  });
  const GridField p = makeTargetDensity("image:" + path, g, CellMask(), options);
  EXPECT_NEAR(p.leftCols(4).sum() / p.rightCols(4).sum(), 0.2126 / 0.7152, 1e-6);
}

// The raster image: and obstacle masks share: pixel (row, column) from the top left, Rec. 709 luma of the
// 8-bit RGB over 255, times alpha over 255 (transparent is black).
TEST(TargetTest, ImageLuminanceIsReadRowZeroFirstLumaTimesAlpha) {
  const int w = 3, h = 2;
  const unsigned char rgba[h][w][4] = {{{255, 255, 255, 255}, {255, 0, 0, 255}, {0, 255, 0, 255}},
                                       {{0, 0, 255, 255}, {200, 100, 50, 51}, {255, 255, 255, 0}}};
  const std::string path = tempDir().file("rgba.png");
  ASSERT_NE(stbi_write_png(path.c_str(), w, h, 4, &rgba[0][0][0], 4 * w), 0);
  const LuminanceImage image = readImageLuminance("mask", path);
  ASSERT_EQ(image.width_px, w);
  ASSERT_EQ(image.height_px, h);
  ASSERT_EQ(image.luminance.size(), 6u);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const unsigned char* p = rgba[r][c];
      const double expected = (0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]) / 255.0 * (p[3] / 255.0);
      EXPECT_NEAR(image.at(r, c), expected, 1e-6) << "row " << r << ", column " << c;
    }
  try {
    readImageLuminance("obstacle mask 'image:x'", tempDir().file("absent.png"));
    ADD_FAILURE() << "no error for a missing file";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("obstacle mask 'image:x': file '" + tempDir().file("absent.png") + "' not found"),
              std::string::npos)
        << e.what();
  }
}

TEST(TargetTest, DownsamplingAveragesPixelAreas) {
  // Alternate black/white columns, two pixels per cell: area averaging gives exactly uniform
  // (point sampling would alias to all black or all white).
  const Grid g{32, 32, 1.0, 1.0};
  TargetOptions options;
  options.smoothing_m = 0.0;
  options.floor_fraction = 0.0;
  const std::string path = writePng("stripes.png", 64, 64, [](int col, int) {
    return col % 2 == 0 ? Rgb{255, 255, 255} : Rgb{0, 0, 0};
  });
  const GridField p = makeTargetDensity("image:" + path, g, CellMask(), options);
  EXPECT_NEAR(p.maxCoeff(), 1.0, 1e-12);
  EXPECT_NEAR(p.minCoeff(), 1.0, 1e-12);
}

TEST(TargetTest, UpsamplingInterpolatesBilinearly) {
  // A 2 x 1 image (black | white) on 8 cells: linear ramp between the two pixel centres.
  const Grid g{8, 2, 1.0, 1.0};
  TargetOptions options;
  options.smoothing_m = 0.0;
  options.floor_fraction = 0.0;
  const std::string path =
      writePng("ramp.png", 2, 1, [](int col, int) { return col == 0 ? Rgb{0, 0, 0} : Rgb{255, 255, 255}; });
  const GridField p = makeTargetDensity("image:" + path, g, CellMask(), options);
  // Cell centres 1/16 .. 15/16; pixel centres 1/4 and 3/4: clamp outside, linear inside.
  const double ramp[8] = {0, 0, 0.125, 0.375, 0.625, 0.875, 1, 1};
  double total = 0;
  for (double r : ramp) total += r;
  for (int ix = 0; ix < 8; ++ix) EXPECT_NEAR(p(0, ix), ramp[ix] / (total / 8.0), 1e-12) << ix;
}

TEST(TargetTest, TextSpellsTheWordInsideTheMargin) {
  const Grid g{96, 48, 2.0, 1.0};
  TargetOptions options;
  options.smoothing_m = 0.0;
  options.floor_fraction = 0.0;
  const GridField t = makeTargetDensity("text:T", g, CellMask(), options);
  // A 'T': its bar is high and wide, its stem central; nothing in the margin.
  const int top_row = static_cast<int>(0.85 / g.dy()), low_row = static_cast<int>(0.2 / g.dy());
  const int centre = g.nx / 2;
  EXPECT_GT(t(low_row, centre), 0.0);
  EXPECT_EQ(t(low_row, centre - 12), 0.0);  // beside the stem
  EXPECT_GT(t(top_row, centre - 8), 0.0);   // under the bar's left arm
  EXPECT_EQ(t.row(0).maxCoeff(), 0.0);
  EXPECT_EQ(t.row(g.ny - 1).maxCoeff(), 0.0);
  EXPECT_EQ(t.col(0).maxCoeff(), 0.0);
}

TEST(TargetTest, ErrorsNameTheProblem) {
  const std::string unknown = errorOf("blob");
  for (const char* fragment : {"'blob'", "two-blobs", "ring", "image:PATH", "text:WORD", "cosine:"})
    EXPECT_NE(unknown.find(fragment), std::string::npos) << unknown;
  const std::string missing = tempDir().file("no_such.png");
  expectError("image:" + missing, "not found");
  expectError("image:" + missing, missing);
  expectError("image:", "no file");
  expectError("image:" + writeBytes("garbage.png", "this is not an image at all"), "not a readable image");
  expectError("image:" + writeBytes("empty.png", ""), "empty");
  expectError("image:" + writePng("black.png", 4, 4, [](int, int) { return Rgb{0, 0, 0}; }), "all black");
}

TEST(TargetTest, OversizedImageIsRejectedFromItsHeader) {
  // A real 1 x 1 PNG whose header is patched to claim 20000 px: stbi_info reads only the
  // header (stb_image does not check chunk CRCs), so the size check fires before decoding.
  const std::string small = writePng("one.png", 1, 1, [](int, int) { return Rgb{255, 255, 255}; });
  std::ifstream in(small, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 24u);
  const unsigned width = 20000;  // IHDR width, big-endian, at byte 16
  bytes[16] = static_cast<char>(width >> 24), bytes[17] = static_cast<char>(width >> 16);
  bytes[18] = static_cast<char>(width >> 8), bytes[19] = static_cast<char>(width);
  expectError("image:" + writeBytes("huge.png", bytes), "16384");
}

TEST(TargetTest, TextErrors) {
  expectError("text:", "empty");
  expectError("text:   ", "drawable glyph");
  expectError("text:\xEE\x80\x80", "drawable glyph");  // U+E000, private use: not in DejaVu
  TargetOptions bad_font;
  bad_font.font_path = tempDir().file("nofont.ttf");
  expectError("text:Hi", "not found", CellMask(), bad_font);
  bad_font.font_path = writeBytes("bad.ttf", "not a font");
  expectError("text:Hi", "not a readable TrueType font", CellMask(), bad_font);
}

TEST(TargetTest, MaskErrors) {
  const Grid g{32, 32, 1.0, 1.0};
  expectError("uniform", "mask is 3 x 32", CellMask::Zero(3, 32));
  expectError("uniform", "every cell is inside an obstacle", CellMask::Ones(32, 32));
  // A shape entirely inside an obstacle: the top row image, unsmoothed, under a mask there.
  CellMask top = CellMask::Zero(32, 32);
  top.bottomRows(16).setOnes();  // rows with the largest y: the bright row and its fade
  TargetOptions sharp;
  sharp.smoothing_m = 0.0;
  expectError("image:" + brightTopRowImage(), "whole shape lies inside obstacles", top, sharp, g);
}

TEST(TargetTest, CosineAndOptionErrors) {
  for (const char* spec : {"cosine:1.5,1,0.5", "cosine:-1,1,0.5", "cosine:1,1,1.5", "cosine:1,1,0",
                           "cosine:1,1", "cosine:1,1,0.5,2", "cosine:a,1,0.5", "cosine:0,0,0.5",
                           "cosine:1,1,", "cosine:"})
    expectError(spec, std::string("'") + spec + "'");
  expectError("cosine:1,1,1.5", "AMP");
  TargetOptions negative;
  negative.smoothing_m = -0.1;
  expectError("uniform", "smoothing", CellMask(), negative);
  TargetOptions full_floor;
  full_floor.floor_fraction = 1.0;
  expectError("uniform", "floor_fraction", CellMask(), full_floor);
}

TEST(TargetTest, DefaultFontExists) { EXPECT_TRUE(std::filesystem::exists(defaultFontPath())); }

// Found by png_target_fuzz: a zero-length IDAT chunk (legal PNG) makes stb_image memcpy from a null
// buffer. It must still decode, and to the same target as the file without the empty chunk.
TEST(TargetTest, EmptyIdatChunkDecodesLikeTheFileWithoutIt) {
  const std::string path = brightTopRowImage();
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 33u);
  const std::string empty_idat("\0\0\0\0IDAT\x35\xaf\x06\x1e", 12);  // length 0, type, CRC of "IDAT"
  const std::string patched = writeBytes("empty_idat.png", bytes.substr(0, 33) + empty_idat + bytes.substr(33));
  const Grid g{32, 32, 1.0, 1.0};
  const GridField expected = makeTargetDensity("image:" + path, g, CellMask(), TargetOptions());
  const GridField actual = makeTargetDensity("image:" + patched, g, CellMask(), TargetOptions());
  EXPECT_EQ(actual, expected);
}

// Found by png_target_fuzz: stb_image's PNM reader overflowed its buffer on a 16-bit PGM (maxval > 255),
// even one without pixel data, and overflowed int on long header numbers. PGM/PPM are refused.
TEST(TargetTest, PnmIsRefused) {
  expectError("image:" + writeBytes("deep.pgm", "P5  2556 33 25563 "), "PGM/PPM");
  expectError("image:" + writeBytes("deep.ppm", std::string("P6 1 1 65535\n\xff\xff\0\0\0\0", 19)), "PGM/PPM");
  expectError("image:" + writeBytes("long.pgm", "P5 3 35999999999999999999999 255\n"), "convert it to PNG");
}

// Found by png_target_fuzz: a 27-byte file read as TGA claimed 16384 x 13312 px, which stb_image
// "decodes" from nothing (1.7 GB, seconds). Images are also capped in pixels, from the header.
TEST(TargetTest, ImageOverThePixelBudgetIsRejectedFromItsHeader) {
  std::string tga(18, '\0');  // uncompressed true-colour TGA header, no pixel data
  tga[2] = 2;
  tga[12] = 0x00, tga[13] = 0x40;  // width 16384, little-endian
  tga[14] = 0x00, tga[15] = 0x34;  // height 13312
  tga[16] = 32;                    // bits per pixel
  expectError("image:" + writeBytes("huge.tga", tga), "more than 64 Mpx");
}


// --- targets from arrays (npy:PATH, csv:PATH) ------------------------------------------------------

// A .npy file as numpy.save writes it (version 1.0, C order), float64 or float32.
std::string writeNpy(const std::string& name, const GridField& a, bool float32 = false,
                     const std::string& shape_override = "") {
  std::string header = std::string("{'descr': '") + (float32 ? "<f4" : "<f8") + "', 'fortran_order': False, 'shape': " +
                       (shape_override.empty() ? "(" + std::to_string(a.rows()) + ", " + std::to_string(a.cols()) + ")"
                                               : shape_override) +
                       ", }";
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string bytes = std::string("\x93NUMPY\x01\x00", 8);
  bytes += static_cast<char>(header.size() & 0xff);
  bytes += static_cast<char>(header.size() >> 8);
  bytes += header;
  for (Eigen::Index k = 0; k < a.size(); ++k) {
    if (float32) {
      const float f = static_cast<float>(a.data()[k]);
      bytes.append(reinterpret_cast<const char*>(&f), 4);
    } else {
      bytes.append(reinterpret_cast<const char*>(a.data() + k), 8);
    }
  }
  return writeBytes(name, bytes);
}

std::string csvOf(const GridField& a) {
  std::ostringstream out;
  out.precision(17);
  out << "# a density, row 0 = smallest y\n";
  for (Eigen::Index r = 0; r < a.rows(); ++r) {
    for (Eigen::Index c = 0; c < a.cols(); ++c) out << (c ? "," : "") << a(r, c);
    out << "\n";
  }
  return out.str();
}

TEST(TargetTest, ArrayOfTheGridShapeIsTakenCellForCellRowZeroAtTheBottom) {
  const Grid g{12, 8, 1.5, 1.0};  // nx = 12, ny = 8
  TargetOptions options;
  options.smoothing_m = 0.0;
  options.floor_fraction = 0.0;
  GridField a = GridField::Zero(8, 12);
  a(0, 3) = 2.0;  // bottom row
  a(5, 10) = 1.0;
  const GridField expected = (a / integrate(g, a)).eval();
  for (const std::string& spec :
       {"npy:" + writeNpy("a64.npy", a), "npy:" + writeNpy("a32.npy", a, true), "csv:" + writeBytes("a.csv", csvOf(a))}) {
    const GridField p = makeTargetDensity(spec, g, CellMask(), options);
    EXPECT_NEAR((p - expected).cwiseAbs().maxCoeff(), 0.0, 1e-12) << spec;
    EXPECT_NEAR(integrate(g, p), 1.0, 1e-12);
    EXPECT_EQ(p(0, 3), p.maxCoeff()) << "row 0 of the file is the smallest y";
  }
  // Fields written by a run (fields/p_star.npy is (T, ny, nx)) need one frame: a 3-D array is refused.
  expectError("npy:" + writeNpy("three_d.npy", a, false, "(1, 8, 12)"), "2-D", CellMask(), options, g);
}

TEST(TargetTest, ArrayOfAnotherShapeIsStretchedOverTheArena) {
  const Grid g{16, 16, 1.0, 1.0};
  TargetOptions options;
  options.smoothing_m = 0.0;
  options.floor_fraction = 0.0;
  GridField a = GridField::Zero(4, 8);
  a.row(0).setConstant(1.0);  // the bottom quarter
  const GridField p = makeTargetDensity("npy:" + writeNpy("stretch.npy", a), g, CellMask(), options);
  EXPECT_GT(p.topRows(4).minCoeff(), 0.6 * p.maxCoeff());  // grid row 0 = smallest y
  EXPECT_EQ(p.bottomRows(10).maxCoeff(), 0.0);
}

TEST(TargetTest, ArrayErrorsNameTheFileTheCellAndTheRule) {
  GridField a = GridField::Constant(32, 32, 1.0);
  a(4, 7) = -0.25;
  expectError("npy:" + writeNpy("negative.npy", a), "row 4, column 7 is negative");
  a(4, 7) = std::nan("");
  expectError("npy:" + writeNpy("nan.npy", a), "row 4, column 7 is not finite");
  expectError("csv:" + writeBytes("nan.csv", csvOf(a)), "row 4, column 7 is not finite");
  expectError("npy:" + writeNpy("zero.npy", GridField::Zero(32, 32)), "no mass");
  expectError("csv:" + writeBytes("ragged.csv", "1,2,3\n4,5\n"), "line 2 has 2 values");
  expectError("csv:" + writeBytes("word.csv", "1,2\n3,abc\n"), "line 2 (row 1, column 1): 'abc' is not a number");
  expectError("npy:" + writeBytes("not.npy", "hello"), "not a .npy file");
  const std::string path = writeBytes("int.npy", "");
  {
    std::string h = "{'descr': '<i8', 'fortran_order': False, 'shape': (2, 2), }";
    std::string bytes = std::string("\x93NUMPY\x01\x00", 8) + static_cast<char>(h.size()) + '\0' + h + std::string(32, '\0');
    writeBytes("int.npy", bytes);
  }
  expectError("npy:" + path, "dtype '<i8' is not supported");
  expectError("npy:" + path, path);
  expectError("npy:" + writeNpy("short.npy", a, false, "(40, 32)"), "needs 10240 data bytes");
  expectError("npy:", "no file given");
  expectError("csv:" + tempDir().file("missing.csv"), "not found");
}

// Issue 25: an array's scale is arbitrary. Two cells of 1e308 overflowed the mass (p* came out with
// mass 0.01, the floor alone); cells of 1e-320 made the normalisation infinite (a runtime fault).
TEST(TargetTest, ArraysOfAnyScaleBecomeTheSameDensity) {
  const Grid g{16, 8, 2.0, 1.0};
  TargetOptions options;  // the default smoothing and floor
  GridField shape = GridField::Zero(8, 16);
  shape(2, 3) = shape(2, 4) = 1.0;
  const GridField reference = makeTargetFromArray(shape, "unit", g, CellMask(), options);
  for (const double scale : {1e308, 1e-320, 1e150, 1e-150}) {
    const GridField scaled = (shape * scale).eval();
    for (const GridField& p : {makeTargetFromArray(scaled, "scaled", g, CellMask(), options),
                               makeTargetDensity("npy:" + writeNpy("scaled.npy", scaled), g, CellMask(), options)}) {
      ASSERT_TRUE(p.allFinite()) << scale;
      EXPECT_NEAR(integrate(g, p), 1.0, 1e-12) << scale;
      EXPECT_NEAR((p - reference).cwiseAbs().maxCoeff() / reference.maxCoeff(), 0.0, 1e-12) << scale;
    }
  }
  const GridField flat = GridField::Constant(8, 16, 1e-320);  // all subnormal: the uniform density
  const GridField p = makeTargetFromArray(flat, "subnormal", g, CellMask(), options);
  EXPECT_NEAR(p.minCoeff(), 0.5, 1e-12);
  EXPECT_NEAR(p.maxCoeff(), 0.5, 1e-12);
}

// Issue 25: an .npy or a PNG file read as CSV printed its raw bytes in the message. It is named as
// what it is, and any quoted text is printable (control bytes and invalid UTF-8 escaped).
TEST(TargetTest, ABinaryFileReadAsCsvIsNamedWithoutItsBytes) {
  const auto printable = [](const std::string& message) {
    return std::all_of(message.begin(), message.end(), [](char c) {
      const auto byte = static_cast<unsigned char>(c);
      return byte >= 0x20 && byte < 0x7F;
    });
  };
  const std::string npy = errorOf("csv:" + writeNpy("array.npy", GridField::Ones(4, 4)));
  EXPECT_NE(npy.find("is a NumPy .npy array"), std::string::npos) << npy;
  EXPECT_TRUE(printable(npy)) << npy;
  const std::string png = errorOf("csv:" + brightTopRowImage());
  EXPECT_NE(png.find("is a PNG image, not CSV text"), std::string::npos) << png;
  EXPECT_TRUE(printable(png)) << png;
  const std::string bytes = errorOf("csv:" + writeBytes("latin1.csv", std::string("1,2\n3,\xff\x01x\n")));
  EXPECT_NE(bytes.find("'\\xff\\x01x' is not a number"), std::string::npos) << bytes;
  EXPECT_TRUE(printable(bytes)) << bytes;
  const std::string long_cell = errorOf("csv:" + writeBytes("long.csv", "1," + std::string(5000, 'a') + "\n"));
  EXPECT_LT(long_cell.size(), 400u) << "a long cell is cut in the message";
}

// Issue 17: a dim 16-bit image (its brightest pixel 100 of 65535, below one 8-bit step) was read at
// 8 bits, where it is all black; it is read at its own depth.
TEST(TargetTest, DimSixteenBitImageKeepsItsMass) {
  const std::string png(
      "\x89\x50\x4e\x47\x0d\x0a\x1a\x0a\x00\x00\x00\x0d\x49\x48\x44\x52\x00\x00\x00\x04\x00\x00\x00\x04\x10\x00\x00\x00"
      "\x00\xdc\x0a\x1d\xe1\x00\x00\x00\x0f\x49\x44\x41\x54\x78\x9c\x63\x60\x60\x60\x48\x61\xc0\x0f\x00\x0c\xa4\x00\x65"
      "\xcf\x68\xda\x47\x00\x00\x00\x00\x49\x45\x4e\x44\xae\x42\x60\x82",
      72);
  const std::string path = writeBytes("dim16.png", png);
  TargetOptions options;
  options.smoothing_m = 0.0;
  options.floor_fraction = 0.0;
  const Grid g{4, 4, 1.0, 1.0};
  const GridField p = makeTargetDensity("image:" + path, g, CellMask(), options);
  // All the mass in the one lit pixel: column 1 of the top row (row 3, the largest y).
  EXPECT_NEAR(p(3, 1) * g.cellArea(), 1.0, 1e-9);
}

// Issue 17: characters the font lacks were dropped without a word.
TEST(TargetTest, MissingGlyphsAreWarnedAbout) {
  std::vector<std::string> warnings;
  TargetOptions options;
  options.warnings = &warnings;
  // U+4E2D (a CJK ideograph): DejaVu has no CJK (it does draw some emoji, e.g. U+1F600).
  makeTargetDensity("text:A\xe4\xb8\xad" "B", Grid{64, 32, 2.0, 1.0}, CellMask(), options);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("without a glyph"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("U+4E2D"), std::string::npos) << warnings[0];
  warnings.clear();
  makeTargetDensity("text:AB", Grid{64, 32, 2.0, 1.0}, CellMask(), options);
  EXPECT_TRUE(warnings.empty());
}

// Issue 17: errors about the initial distribution say "initial", not "target".
TEST(TargetTest, MessagesNameTheParameter) {
  TargetOptions options;
  options.parameter = "initial";
  expectError("nosuch", "unknown initial 'nosuch'", CellMask(), options);
  expectError("image:/nonexistent/x.png", "initial 'image:/nonexistent/x.png': file", CellMask(), options);
}

// checkTargetSpec refuses what makeTargetDensity would refuse from the spec and the header, and
// decodes nothing: a file with a valid header but corrupt pixels passes the check.
TEST(TargetTest, CheckingASpecReadsOnlyTheHeader) {
  const TargetOptions options;
  for (const char* spec : {"nosuch", "cosine:1,2", "image:", "image:/nonexistent/x.png", "image:/dev/zero", "text:"}) {
    EXPECT_THROW(checkTargetSpec(spec, options), InputError) << spec;
    EXPECT_THROW(makeTargetDensity(spec, Grid{8, 8, 1.0, 1.0}, CellMask(), options), InputError) << spec;
  }
  for (const char* spec : {"two-blobs", "cosine:1,2,0.5", "text:HI"}) EXPECT_NO_THROW(checkTargetSpec(spec, options));
  EXPECT_THROW(checkTargetSpec("npy:", options), InputError);
  EXPECT_THROW(checkTargetSpec("csv:" + writeBytes("check_word.csv", "1,x\n"), options), InputError);
  EXPECT_NO_THROW(checkTargetSpec("csv:" + writeBytes("check_ok.csv", "1,2\n3,4\n"), options));
  std::string bytes = std::string(std::istreambuf_iterator<char>(std::ifstream(brightTopRowImage(), std::ios::binary).rdbuf()), {});
  bytes.resize(40);  // IHDR intact, pixels gone
  const std::string truncated = writeBytes("header_only.png", bytes);
  EXPECT_NO_THROW(checkTargetSpec("image:" + truncated, options));
  EXPECT_THROW(makeTargetDensity("image:" + truncated, Grid{8, 8, 1.0, 1.0}, CellMask(), options), InputError);
}

}  // namespace
}  // namespace swarm::control
