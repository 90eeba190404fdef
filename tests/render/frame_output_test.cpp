#include "swarm/render/frame_output.hpp"

#include <gtest/gtest.h>
#include <stb_image.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "demo_snapshot.hpp"
#include "swarm/render/scene.hpp"

namespace swarm::render {
namespace {

std::filesystem::path tempDir() {
  auto dir = std::filesystem::temp_directory_path() /
             ("swarm_frames_test_" + std::to_string(::getpid()) + "_" +
              ::testing::UnitTest::GetInstance()->current_test_info()->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

std::string run(const std::string& cmd) {
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");  // test helper only; the library uses posix_spawn
  if (!p) return out;
  std::array<char, 256> buf;
  while (std::fgets(buf.data(), buf.size(), p)) out += buf.data();
  ::pclose(p);
  return out;
}

std::map<std::string, std::string> probe(const std::filesystem::path& file) {
  std::map<std::string, std::string> kv;
  const std::string out = run(
      "ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames,codec_name,pix_fmt "
      "-show_entries format=duration -of default=nw=1 '" + file.string() + "'");
  std::size_t start = 0;
  while (start < out.size()) {
    const std::size_t end = out.find('\n', start), eq = out.find('=', start);
    if (eq < end) kv[out.substr(start, eq - start)] = out.substr(eq + 1, end - eq - 1);
    start = end == std::string::npos ? out.size() : end + 1;
  }
  return kv;
}

TEST(FrameOutput, VideoHasTheFramesAndDurationSubmitted) {
  if (findFfmpeg().empty() || run("command -v ffprobe").empty()) GTEST_SKIP() << "ffmpeg/ffprobe not on PATH";
  const auto dir = tempDir();
  FrameOutput::Options o;
  o.video_path = (dir / "run.mp4").string();
  o.width = 320;
  o.height = 240;
  o.fps = 10;
  {
    FrameOutput out(o);
    for (int i = 0; i < 30; ++i) out.submit(testing::makeDemoSnapshot(100, i * 0.1, false, 32));
    out.close();
    EXPECT_EQ(out.framesWritten(), 30u);
    out.close();  // idempotent
  }
  const auto info = probe(dir / "run.mp4");
  EXPECT_EQ(info.count("nb_read_frames") ? info.at("nb_read_frames") : "", "30");
  EXPECT_EQ(info.count("codec_name") ? info.at("codec_name") : "", "h264");
  EXPECT_EQ(info.count("pix_fmt") ? info.at("pix_fmt") : "", "yuv420p");
  ASSERT_TRUE(info.count("duration"));
  EXPECT_NEAR(std::stod(info.at("duration")), 3.0, 0.11);
  std::filesystem::remove_all(dir);
}

TEST(FrameOutput, PngFramesAreNumberedInSubmitOrder) {
  const auto dir = tempDir();
  FrameOutput::Options o;
  o.frames_dir = (dir / "frames").string();  // created
  o.width = 200;
  o.height = 200;
  o.layout.panels = {Panel::Swarm};
  o.layout.columns = 1;
  o.layout.overlay = false;
  o.layout.coloring = Layout::RobotColoring::Palette;
  o.png_threads = 3;
  o.queue_capacity = 2;
  const int frames = 12;
  Snapshot s;
  s.positions_m.resize(1, 2);
  s.radii_m = ScalarArray::Constant(1, 0.03);
  const auto xOf = [](int i) { return 0.1 + 0.8 * i / (frames - 1.0); };
  {
    FrameOutput out(o);
    for (int i = 0; i < frames; ++i) {
      s.positions_m << xOf(i), 0.5;
      out.submit(s);
    }
  }  // destructor closes
  const Viewport plot = buildScene(s, o.layout, 200, 200).panels[0].plot;
  const double k = plot.width;  // 1 m arena
  for (int i = 0; i < frames; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%06d.png", i);
    int w, h, n;
    unsigned char* data = stbi_load((dir / "frames" / name).c_str(), &w, &h, &n, 3);
    ASSERT_NE(data, nullptr) << name;
    const int x = static_cast<int>(plot.x + xOf(i) * k), y = static_cast<int>(plot.y + 0.5 * plot.height);
    const unsigned char* p = data + (y * w + x) * 3;
    EXPECT_EQ((Rgb{p[0], p[1], p[2]}), paletteColor(0)) << name;
    stbi_image_free(data);
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "frames" / "frame_000012.png"));
  std::filesystem::remove_all(dir);
}

TEST(FrameOutput, RejectsBadOptionsBeforeStarting) {
  FrameOutput::Options odd;
  odd.video_path = "/tmp/odd.mp4";
  odd.width = 321;
  odd.height = 240;
  EXPECT_THROW(FrameOutput{odd}, InputError);

  FrameOutput::Options unwritable;
  unwritable.frames_dir = "/proc/swarm_no_such_dir";
  unwritable.width = 64;
  unwritable.height = 64;
  try {
    FrameOutput out(unwritable);
    FAIL() << "expected an exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/proc/swarm_no_such_dir"), std::string::npos) << e.what();
  }

  FrameOutput::Options no_ffmpeg;
  no_ffmpeg.video_path = "/tmp/x.mp4";
  const std::string path = std::getenv("PATH");
  ::setenv("PATH", "/nonexistent", 1);
  EXPECT_TRUE(findFfmpeg().empty());
  EXPECT_THROW(FrameOutput{no_ffmpeg}, std::runtime_error);
  ::setenv("PATH", path.c_str(), 1);
}

TEST(FrameOutput, NothingRequestedStillRendersAndCounts) {
  FrameOutput::Options o;
  o.width = 64;
  o.height = 64;
  FrameOutput out(o);
  out.submit(testing::makeDemoSnapshot(10, 0.0, false, 16));
  out.close();
  EXPECT_EQ(out.framesWritten(), 1u);
  EXPECT_THROW(out.submit(Snapshot{}), std::logic_error);
}

// Issue 25: an "ffmpeg" that took every frame and exited 0 without writing the file left a run that
// said complete. No file (or an empty one) after frames is an error naming the video.
TEST(FrameOutput, AnFfmpegThatWritesNoFileIsAnError) {
  const auto dir = tempDir();
  std::filesystem::create_directories(dir / "bin");
  { std::ofstream(dir / "bin" / "ffmpeg") << "#!/bin/sh\ncat > /dev/null\nexit 0\n"; }
  std::filesystem::permissions(dir / "bin" / "ffmpeg", std::filesystem::perms::owner_all);
  const std::string path = std::getenv("PATH");
  ::setenv("PATH", ((dir / "bin").string() + ":" + path).c_str(), 1);  // cat from the system
  FrameOutput::Options o;
  o.video_path = (dir / "run.mp4").string();
  o.width = 64;
  o.height = 48;
  o.fps = 10;
  std::string message;
  try {
    FrameOutput out(o);
    for (int i = 0; i < 3; ++i) out.submit(testing::makeDemoSnapshot(10, i * 0.1, false, 8));
    out.close();
  } catch (const std::runtime_error& e) {
    message = e.what();
  }
  ::setenv("PATH", path.c_str(), 1);
  EXPECT_NE(message.find("exited with status 0 but left no file after 3 frames"), std::string::npos) << message;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace swarm::render
