#include "video_pipe.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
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
}

VideoPipe::~VideoPipe() {
  try {
    finish();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
  }
}

std::string VideoPipe::describeExit() {
  int status = 0;
  if (pid_ > 0) {
    while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    pid_ = -1;
  }
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("was killed by signal ") + strsignal(WTERMSIG(status));
  return "ended";
}

void VideoPipe::write(const Image& frame) {
  if (frame.width != width_ || frame.height != height_)
    throw std::invalid_argument("video: frame is " + std::to_string(frame.width) + "x" +
                                std::to_string(frame.height) + ", the video " + std::to_string(width_) + "x" +
                                std::to_string(height_));
  if (fd_ < 0) throw std::runtime_error("video '" + path_ + "': already finished");
  const std::uint8_t* data = frame.rgb.data();
  std::size_t left = frame.rgb.size();
  while (left > 0) {
    const ssize_t n = ::write(fd_, data, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      ::close(fd_);
      fd_ = -1;
      if (e == EPIPE) throw std::runtime_error("video '" + path_ + "': ffmpeg " + describeExit() +
                                               " while encoding (see its messages above)");
      throw std::runtime_error("video '" + path_ + "': writing to ffmpeg failed: " + std::strerror(e));
    }
    data += n;
    left -= static_cast<std::size_t>(n);
  }
}

void VideoPipe::finish() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (pid_ > 0) {
    const std::string how = describeExit();
    if (how != "exited with status 0") throw std::runtime_error("video '" + path_ + "': ffmpeg " + how);
  }
}

}  // namespace swarm::render
