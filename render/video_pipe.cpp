#include "video_pipe.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <swarm/common/stop.hpp>

#include <cerrno>
#include <chrono>
#include <limits>
#include <thread>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <vector>

extern char** environ;

namespace swarm::render {

VideoPipe::VideoPipe(const std::string& ffmpeg, const std::string& path, int width, int height, double fps)
    : path_(path), width_(width), height_(height) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0)
    throw std::runtime_error(std::string("video: pipe failed: ") + std::strerror(errno));
  char size[32], rate[32];
  std::snprintf(size, sizeof size, "%dx%d", width, height);
  std::snprintf(rate, sizeof rate, "%.6g", fps);
  std::vector<std::string> args = {ffmpeg, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
                                   "-s", size, "-r", rate, "-i", "-", "-c:v", "libx264", "-preset",
                                   "veryfast", "-pix_fmt", "yuv420p", "-movflags",
                                   "+frag_keyframe+empty_moov+default_base_moof", path};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[0], STDIN_FILENO);  // dup2 clears O_CLOEXEC on fd 0
  // ffmpeg starts with default signal handling and an empty mask, whatever the calling thread uses.
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none, pipe_only;
  sigemptyset(&none);
  sigemptyset(&pipe_only);
  sigaddset(&pipe_only, SIGPIPE);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &pipe_only);
  // ffmpeg gets its own process group: a terminal's Ctrl-C must reach only the simulation, which
  // then finishes its period and closes the pipe so ffmpeg writes a complete file.
  posix_spawnattr_setpgroup(&attr, 0);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETPGROUP);
  const int err = ::posix_spawn(&pid_, ffmpeg.c_str(), &actions, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attr);
  ::close(fds[0]);
  if (err != 0) {
    ::close(fds[1]);
    throw std::runtime_error("video: cannot start '" + ffmpeg + "': " + std::strerror(err));
  }
  fd_ = fds[1];
  // Non-blocking, so write() can watch the stop request while ffmpeg is slow or stalled.
  ::fcntl(fd_, F_SETFL, ::fcntl(fd_, F_GETFL) | O_NONBLOCK);
}

VideoPipe::~VideoPipe() {
  try {
    finish();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
  }
}

bool VideoPipe::waitForExit(double seconds_after_stop) {
  using Clock = std::chrono::steady_clock;
  Clock::time_point stop_seen{};
  while (pid_ > 0) {
    const pid_t done = ::waitpid(pid_, &status_, WNOHANG);
    if (done == pid_ || (done < 0 && errno != EINTR)) {
      pid_ = -1;
      return true;
    }
    if (stopRequested()) {
      if (stop_seen == Clock::time_point{}) stop_seen = Clock::now();
      if (std::chrono::duration<double>(Clock::now() - stop_seen).count() >= seconds_after_stop) return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

std::string VideoPipe::describeExit() {
  waitForExit(std::numeric_limits<double>::infinity());
  if (WIFEXITED(status_)) return "exited with status " + std::to_string(WEXITSTATUS(status_));
  if (WIFSIGNALED(status_)) return std::string("was killed by signal ") + strsignal(WTERMSIG(status_));
  return "ended";
}

// After a stop request, an ffmpeg that takes no data (stopped, or stuck on its output) must not
// hold the run: close the pipe, give it a moment to finish the file, then end it. The video keeps
// the fragments ffmpeg had written (fragmented MP4).
void VideoPipe::abandon(const char* why, double grace_s) {
  abandoned_ = true;
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (pid_ > 0 && !waitForExit(grace_s)) {
    ::kill(pid_, SIGKILL);  // works on a stopped process too
    while (::waitpid(pid_, &status_, 0) < 0 && errno == EINTR) {
    }
    pid_ = -1;
  }
  std::fprintf(stderr, "video '%s': warning: %s after the stop request; given up (the file keeps what ffmpeg had "
                       "written)\n", path_.c_str(), why);
}

void VideoPipe::write(const Image& frame) {
  using Clock = std::chrono::steady_clock;
  if (frame.width != width_ || frame.height != height_)
    throw std::invalid_argument("video: frame is " + std::to_string(frame.width) + "x" +
                                std::to_string(frame.height) + ", the video " + std::to_string(width_) + "x" +
                                std::to_string(height_));
  if (abandoned_) return;  // the run is stopping; ffmpeg was given up
  if (fd_ < 0) throw std::runtime_error("video '" + path_ + "': already finished");
  ++frames_written_;
  const std::uint8_t* data = frame.rgb.data();
  std::size_t left = frame.rgb.size();
  auto last_progress = Clock::now();
  while (left > 0) {
    const ssize_t n = ::write(fd_, data, left);
    if (n > 0) {
      data += n;
      left -= static_cast<std::size_t>(n);
      last_progress = Clock::now();
      continue;
    }
    const int e = errno;
    if (n < 0 && e == EINTR) continue;
    if (n < 0 && (e == EAGAIN || e == EWOULDBLOCK)) {
      const double stalled_s = std::chrono::duration<double>(Clock::now() - last_progress).count();
      if (stopRequested() && stalled_s >= kStallAfterStopSeconds) {
        abandon("ffmpeg accepted no data for 1 s", kStallAfterStopSeconds);
        return;
      }
      if (stalled_s >= kStallLimitSeconds) {
        ::close(fd_);
        fd_ = -1;
        ::kill(pid_, SIGKILL);
        describeExit();
        throw std::runtime_error("video '" + path_ + "': ffmpeg accepted no data for " +
                                 std::to_string(static_cast<int>(kStallLimitSeconds)) +
                                 " s (stopped, or stuck writing its output); it was ended");
      }
      pollfd ready{fd_, POLLOUT, 0};
      ::poll(&ready, 1, 100);  // wakes for the stop request at least ten times a second
      continue;
    }
    ::close(fd_);
    fd_ = -1;
    if (e == EPIPE) throw std::runtime_error("video '" + path_ + "': ffmpeg " + describeExit() +
                                             " while encoding (see its messages above)");
    throw std::runtime_error("video '" + path_ + "': writing to ffmpeg failed: " + std::strerror(e));
  }
}

void VideoPipe::finish() {
  if (abandoned_) return;
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (pid_ > 0) {
    if (!waitForExit(kStallAfterStopSeconds)) {
      abandon("ffmpeg did not finish within 1 s", 0.0);
      return;
    }
    const std::string how = describeExit();
    if (how != "exited with status 0") throw std::runtime_error("video '" + path_ + "': ffmpeg " + how);
    struct stat info {};
    if (frames_written_ > 0 && (::stat(path_.c_str(), &info) != 0 || info.st_size == 0))
      throw std::runtime_error("video '" + path_ + "': ffmpeg exited with status 0 but left " +
                               (::stat(path_.c_str(), &info) != 0 ? std::string("no file") : std::string("an empty file")) +
                               " after " + std::to_string(frames_written_) + " frames (is the ffmpeg on PATH a real one?)");
  }
}

}  // namespace swarm::render
