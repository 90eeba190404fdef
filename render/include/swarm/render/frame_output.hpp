// PNG frames and/or an H.264 video, produced beside the simulation on their own threads.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "swarm/render/layout.hpp"
#include "swarm/render/snapshot.hpp"

namespace swarm::render {

// Absolute path of ffmpeg found on PATH, "" if none.
std::string findFfmpeg();

class FrameOutput {
 public:
  struct Options {
    std::string frames_dir;  // "" = no PNG frames; else frames_dir/frame_%06d.png (created if missing)
    std::string video_path;  // "" = no video; else raw rgb24 piped to ffmpeg -> H.264 yuv420p fragmented mp4
    int width = 1920, height = 1080;  // video needs even sizes: odd ones are rejected (InputError)
    double fps = 30;
    Layout layout;
    std::size_t queue_capacity = 8;  // snapshots waiting to be rendered
    int png_threads = 2;             // PNG encoders working on frames in parallel
  };

  // Throws (before the simulation starts) if ffmpeg is missing when video is requested, a directory is
  // not writable, the size is invalid, or the GL context cannot be created.
  explicit FrameOutput(Options options);
  ~FrameOutput();  // calls close(); errors are printed to stderr, not thrown
  FrameOutput(const FrameOutput&) = delete;
  FrameOutput& operator=(const FrameOutput&) = delete;

  // Blocks only while the queue is full. Rethrows an error that stopped the output (e.g. ffmpeg died).
  void submit(Snapshot snapshot);
  // Drains the queue, finishes the video (playable file), joins the threads. Idempotent. Throws the first
  // error the output threads hit (once).
  void close();
  std::size_t framesWritten() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace swarm::render
