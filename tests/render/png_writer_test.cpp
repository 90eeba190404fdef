#include "swarm/render/png_writer.hpp"

#include <gtest/gtest.h>
#include <stb_image.h>

#include <filesystem>
#include <random>

#include "demo_snapshot.hpp"
#include "swarm/render/renderer.hpp"

namespace swarm::render {
namespace {

std::filesystem::path tempDir() {
  auto dir = std::filesystem::temp_directory_path() /
             ("swarm_png_test_" + std::to_string(::getpid()) + "_" +
              ::testing::UnitTest::GetInstance()->current_test_info()->name());
  std::filesystem::create_directories(dir);
  return dir;
}

void expectRoundTrip(const Image& img, const std::filesystem::path& path) {
  writePng(path.string(), img);
  int w = 0, h = 0, n = 0;
  unsigned char* data = stbi_load(path.c_str(), &w, &h, &n, 3);
  ASSERT_NE(data, nullptr) << stbi_failure_reason();
  EXPECT_EQ(w, img.width);
  EXPECT_EQ(h, img.height);
  EXPECT_EQ(n, 3);
  EXPECT_TRUE(std::equal(img.rgb.begin(), img.rgb.end(), data));
  stbi_image_free(data);
}

TEST(WritePng, RoundTripGivesTheRenderedBuffer) {
  const auto dir = tempDir();
  Renderer r(320, 240);
  expectRoundTrip(r.renderFrame(testing::makeDemoSnapshot(300, 2.0, true), Layout{}), dir / "frame.png");
  std::filesystem::remove_all(dir);
}

TEST(WritePng, RoundTripOfNoise) {
  const auto dir = tempDir();
  Image img;
  img.resize(37, 23);  // odd width: rows not a multiple of 4 bytes
  std::mt19937 rng(1);
  for (auto& b : img.rgb) b = static_cast<std::uint8_t>(rng());
  expectRoundTrip(img, dir / "noise.png");
  // nothing but the file: the temporary was renamed
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 1);
  std::filesystem::remove_all(dir);
}

TEST(WritePng, FailureNamesThePath) {
  Image img;
  img.resize(4, 4);
  try {
    writePng("/nonexistent_dir_for_test/x.png", img);
    FAIL() << "expected an exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent_dir_for_test/x.png"), std::string::npos) << e.what();
  }
}

TEST(WritePng, RejectsInconsistentImages) {
  Image img;
  img.width = 4;
  img.height = 4;
  std::vector<std::uint8_t> out;
  EXPECT_THROW(encodePng(img, out), std::invalid_argument);
}

}  // namespace
}  // namespace swarm::render
