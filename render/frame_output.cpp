#include "swarm/render/frame_output.hpp"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <future>
#include <mutex>
#include <thread>
#include <vector>

#include "bounded_queue.hpp"
#include "swarm/common/stop.hpp"
#include "swarm/common/types.hpp"
#include "swarm/render/png_writer.hpp"
#include "swarm/render/renderer.hpp"
#include "video_pipe.hpp"

namespace swarm::render {

std::string findFfmpeg() {
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "/usr/local/bin:/usr/bin:/bin";
  std::size_t start = 0;
  while (start <= dirs.size()) {
    const std::size_t end = std::min(dirs.find(':', start), dirs.size());
    std::string dir = dirs.substr(start, end - start);
    const std::string candidate = (dir.empty() ? "." : dir) + "/ffmpeg";
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
    start = end + 1;
  }
  return "";
}

namespace {

void requireWritableDir(const std::filesystem::path& dir, const char* what) {
  const auto d = dir.empty() ? std::filesystem::path(".") : dir;
  std::error_code ec;
  std::filesystem::create_directories(d, ec);
  if (!std::filesystem::is_directory(d) || ::access(d.c_str(), W_OK) != 0)
    throw std::runtime_error(std::string("FrameOutput: ") + what + " directory '" + d.string() +
                             "' is not a writable directory");
}

}  // namespace

struct FrameOutput::Impl {
  struct PngJob {
    std::size_t frame = 0, slot = 0;
  };

  Options options;
  std::unique_ptr<VideoPipe> video;
  BoundedQueue<Snapshot> snapshots;
  BoundedQueue<PngJob> png_jobs;
  BoundedQueue<std::size_t> free_slots;  // images the PNG workers are done with
  std::vector<Image> slots;
  std::thread render_thread;
  std::vector<std::thread> png_threads;
  std::atomic<std::size_t> frames_written{0};
  std::mutex error_mutex;
  std::exception_ptr error;
  bool error_thrown = false, closed = false;

  explicit Impl(Options o)
      : options(std::move(o)),
        snapshots(options.queue_capacity),
        png_jobs(static_cast<std::size_t>(std::max(1, options.png_threads)) + 1),
        free_slots(static_cast<std::size_t>(std::max(1, options.png_threads)) + 2) {
    const int w = options.width, h = options.height;
    if (w <= 0 || h <= 0) throw InputError("FrameOutput: size " + std::to_string(w) + "x" + std::to_string(h) +
                                           " must be positive");
    if (!(options.fps > 0) || !std::isfinite(options.fps))
      throw InputError("FrameOutput: fps " + std::to_string(options.fps) + " must be positive");
    if (!options.video_path.empty()) {
      // yuv420p halves the chroma in both directions, so H.264 needs even sizes; we refuse odd ones
      // rather than silently crop the picture.
      if (w % 2 || h % 2)
        throw InputError("FrameOutput: video size " + std::to_string(w) + "x" + std::to_string(h) +
                         " must have an even width and height (H.264 yuv420p)");
      const std::string ffmpeg = findFfmpeg();
      if (ffmpeg.empty())
        throw std::runtime_error("FrameOutput: video '" + options.video_path +
                                 "' requested but ffmpeg is not on PATH (apt-get install ffmpeg)");
      requireWritableDir(std::filesystem::path(options.video_path).parent_path(), "video");
      video = std::make_unique<VideoPipe>(ffmpeg, options.video_path, w, h, options.fps);
    }
    if (!options.frames_dir.empty()) {
      requireWritableDir(options.frames_dir, "frames");
      slots.resize(static_cast<std::size_t>(std::max(1, options.png_threads)) + 2);
      for (std::size_t i = 0; i < slots.size(); ++i) free_slots.push(i);
      for (int i = 0; i < std::max(1, options.png_threads); ++i) png_threads.emplace_back([this] { pngLoop(); });
    }
    // The GL context lives on the render thread; wait for it so a setup failure throws here.
    std::promise<void> ready;
    auto started = ready.get_future();
    render_thread = std::thread([this, &ready] { renderLoop(ready); });
    try {
      started.get();
    } catch (...) {
      snapshots.close();
      join();
      throw;
    }
  }

  void fail(std::exception_ptr e) {
    {
      std::lock_guard lock(error_mutex);
      if (!error) error = e;
    }
    snapshots.close();  // submit() sees the error instead of blocking on a queue nobody drains
  }

  void renderLoop(std::promise<void>& ready) {
    // A dead ffmpeg must give EPIPE on write, not kill the simulation: SIGPIPE from write() goes to the
    // writing thread, so blocking it here is enough.
    sigset_t pipe_only;
    sigemptyset(&pipe_only);
    sigaddset(&pipe_only, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &pipe_only, nullptr);
    std::unique_ptr<Renderer> renderer;
    try {
      renderer = std::make_unique<Renderer>(options.width, options.height);
      ready.set_value();
    } catch (...) {
      ready.set_exception(std::current_exception());
      png_jobs.close();
      return;
    }
    std::size_t frame = 0;
    try {
      while (auto snapshot = snapshots.pop()) {
        const Image& image = renderer->renderFrame(*snapshot, options.layout);
        if (video) video->write(image);
        if (png_threads.empty()) {
          ++frames_written;
        } else {
          const auto slot = free_slots.pop();
          if (!slot) break;
          slots[*slot].width = image.width;
          slots[*slot].height = image.height;
          slots[*slot].rgb.assign(image.rgb.begin(), image.rgb.end());  // capacity reused after the first frame
          png_jobs.push({frame, *slot});
        }
        ++frame;
      }
      if (video) video->finish();
    } catch (...) {
      fail(std::current_exception());
    }
    png_jobs.close();
  }

  void pngLoop() {
    char name[32];
    while (auto job = png_jobs.pop()) {
      try {
        std::snprintf(name, sizeof name, "frame_%06zu.png", job->frame);
        writePng((std::filesystem::path(options.frames_dir) / name).string(), slots[job->slot]);
        ++frames_written;
      } catch (...) {
        fail(std::current_exception());
      }
      free_slots.push(job->slot);
    }
    free_slots.close();
  }

  void join() {
    if (render_thread.joinable()) render_thread.join();
    for (auto& t : png_threads)
      if (t.joinable()) t.join();
  }

  void rethrowOnce() {
    std::lock_guard lock(error_mutex);
    if (error && !error_thrown) {
      error_thrown = true;
      std::rethrow_exception(error);
    }
  }
};

FrameOutput::FrameOutput(Options options) : impl_(std::make_unique<Impl>(std::move(options))) {}

FrameOutput::~FrameOutput() {
  try {
    close();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "FrameOutput: %s\n", e.what());
  }
}

void FrameOutput::submit(Snapshot snapshot) {
  if (impl_->closed) throw std::logic_error("FrameOutput::submit after close()");
  // A stalled encoder must not hold an interrupted run: after a stop request the frame is dropped
  // once the queue has stayed full for half a second (the run ends at this period anyway).
  const PhaseStopCheck stop("queuing a frame", 0.5);
  if (!impl_->snapshots.push(std::move(snapshot), [&stop] { return stop.due(); })) {
    impl_->rethrowOnce();
    if (stop.due()) return;
    throw std::runtime_error("FrameOutput: output stopped after an earlier error");
  }
}

void FrameOutput::close() {
  if (!impl_->closed) {
    impl_->closed = true;
    impl_->snapshots.close();
    impl_->join();
    if (impl_->video) {
      try {
        impl_->video->finish();  // already done unless the render loop failed
      } catch (...) {
        impl_->fail(std::current_exception());
      }
    }
  }
  impl_->rethrowOnce();
}

std::size_t FrameOutput::framesWritten() const { return impl_->frames_written.load(); }

}  // namespace swarm::render
