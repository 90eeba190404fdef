// ffmpeg child process fed raw rgb24 frames through a pipe (posix_spawn, no shell, no popen).
#pragma once

#include <sys/types.h>

#include <string>

#include "swarm/render/snapshot.hpp"

namespace swarm::render {

class VideoPipe {
 public:
  // Starts ffmpeg writing an H.264 yuv420p fragmented MP4 (playable even if we are killed mid-run).
  VideoPipe(const std::string& ffmpeg, const std::string& path, int width, int height, double fps);
  ~VideoPipe();  // finish() without throwing
  VideoPipe(const VideoPipe&) = delete;
  VideoPipe& operator=(const VideoPipe&) = delete;

  // Throws std::runtime_error if ffmpeg has died (reports its exit status). Call from a thread with
  // SIGPIPE blocked, so a dead reader shows up as EPIPE instead of killing the process.
  void write(const Image& frame);
  // Closes the pipe and waits for ffmpeg; throws if it exited with an error. Idempotent.
  void finish();

 private:
  std::string describeExit();
  std::string path_;
  int width_, height_;
  int fd_ = -1;
  pid_t pid_ = -1;
};

}  // namespace swarm::render
