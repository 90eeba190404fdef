#include "video_pipe.hpp"

#include <gtest/gtest.h>
#include <signal.h>

namespace swarm::render {
namespace {

// A "ffmpeg" that exits at once: writing must fail with a clear message, not kill us with SIGPIPE.
TEST(VideoPipe, ReportsADeadEncoder) {
  sigset_t pipe_only;
  sigemptyset(&pipe_only);
  sigaddset(&pipe_only, SIGPIPE);
  pthread_sigmask(SIG_BLOCK, &pipe_only, nullptr);
  Image frame;
  frame.resize(320, 240);
  VideoPipe pipe("/bin/false", "/tmp/never.mp4", 320, 240, 10);
  try {
    for (int i = 0; i < 200; ++i) pipe.write(frame);  // more than a pipe buffer
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("ffmpeg exited with status 1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(pipe.write(frame), std::runtime_error);
  EXPECT_NO_THROW(pipe.finish());
}

TEST(VideoPipe, MissingExecutableIsNamed) {
  try {
    VideoPipe pipe("/nonexistent/ffmpeg", "/tmp/never.mp4", 320, 240, 10);
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/ffmpeg"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace swarm::render
