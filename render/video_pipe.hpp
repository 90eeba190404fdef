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

  // Throws std::runtime_error if ffmpeg has died (reports its exit status) or has accepted nothing
  // for kStallLimitSeconds. Call from a thread with SIGPIPE blocked, so a dead reader shows up as
  // EPIPE instead of killing the process. Once a stop is requested (swarm::stopRequest()), an
  // ffmpeg that accepts nothing for kStallAfterStopSeconds is given up: the pipe is closed, ffmpeg
  // ended, a warning printed, and later frames are dropped, so an interrupt never waits for it.
  void write(const Image& frame);
  // Closes the pipe and waits for ffmpeg; throws if it exited with an error, or exited 0 without
  // leaving a non-empty file after frames were written (a wrapper that writes nothing). Idempotent. After a
  // stop request it waits at most kStallAfterStopSeconds, then ends ffmpeg.
  void finish();

  static constexpr double kStallLimitSeconds = 120.0;
  static constexpr double kStallAfterStopSeconds = 1.0;

 private:
  std::string describeExit();
  bool waitForExit(double seconds_after_stop);  // true once ffmpeg has been reaped
  void abandon(const char* why, double grace_s);
  std::string path_;
  int width_, height_;
  int fd_ = -1;
  pid_t pid_ = -1;
  int status_ = 0;  // ffmpeg's wait status once reaped
  bool abandoned_ = false;
  long long frames_written_ = 0;
};

}  // namespace swarm::render
