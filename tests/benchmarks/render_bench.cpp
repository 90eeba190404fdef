// render/ throughput: our PNG writer vs stb's, 1080p frame rendering, and FrameOutput end to end.
// Run: build-render/tests/benchmarks/render_bench (see docs/rendering.md for the measured numbers).
#include <benchmark/benchmark.h>
#include <stb_image_write.h>

#include <filesystem>
#include <string>

#include "render/demo_snapshot.hpp"
#include "swarm/render/frame_output.hpp"
#include "swarm/render/png_writer.hpp"
#include "swarm/render/renderer.hpp"

namespace {

using namespace swarm::render;

const std::filesystem::path& benchDir() {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("swarm_render_bench_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

// The same rendered 1080p frame (N = 1024, all four panels) for both PNG writers.
const Image& frame1080() {
  static const Image image = [] {
    Renderer r(1920, 1080);
    return r.renderFrame(testing::makeDemoSnapshot(1024, 2.0, true), Layout{});
  }();
  return image;
}

void BM_PngOwn_1080p(benchmark::State& state) {
  const Image& img = frame1080();
  const std::string path = (benchDir() / "own.png").string();
  for (auto _ : state) writePng(path, img);
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["KB"] = static_cast<double>(std::filesystem::file_size(path)) / 1024.0;
}
BENCHMARK(BM_PngOwn_1080p)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_PngStbDefault_1080p(benchmark::State& state) {
  const Image& img = frame1080();
  const std::string path = (benchDir() / "stb.png").string();
  for (auto _ : state)
    if (!stbi_write_png(path.c_str(), img.width, img.height, 3, img.rgb.data(), img.width * 3))
      state.SkipWithError("stbi_write_png failed");
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["KB"] = static_cast<double>(std::filesystem::file_size(path)) / 1024.0;
}
BENCHMARK(BM_PngStbDefault_1080p)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_RenderFrame_1080p_N1024(benchmark::State& state) {
  Renderer r(1920, 1080);
  Snapshot s = testing::makeDemoSnapshot(1024, 2.0, true);
  for (auto _ : state) {
    s.time_s += 0.02;
    benchmark::DoNotOptimize(r.renderFrame(s, Layout{}).rgb.data());
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
// Wall time: llvmpipe rasterises on its own threads.
BENCHMARK(BM_RenderFrame_1080p_N1024)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_BuildScene_1080p_N1024(benchmark::State& state) {
  const Snapshot s = testing::makeDemoSnapshot(1024, 2.0, true);
  Scene scene;
  for (auto _ : state) {
    buildScene(s, Layout{}, 1920, 1080, scene);
    benchmark::DoNotOptimize(scene.discs.data());
  }
}
BENCHMARK(BM_BuildScene_1080p_N1024)->Unit(benchmark::kMicrosecond);

// End to end: submit `frames` snapshots and close (render + encode + write), frames per second.
void runFrameOutput(benchmark::State& state, bool png, bool video) {
  const int frames = 60;
  const Snapshot s = testing::makeDemoSnapshot(1024, 2.0, true);
  for (auto _ : state) {
    FrameOutput::Options o;
    if (png) o.frames_dir = (benchDir() / "frames").string();
    if (video) o.video_path = (benchDir() / "run.mp4").string();
    o.png_threads = static_cast<int>(state.range(0));
    FrameOutput out(o);
    for (int i = 0; i < frames; ++i) out.submit(s);
    out.close();
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * frames), benchmark::Counter::kIsRate);
}
void BM_FrameOutput_Png_1080p(benchmark::State& state) { runFrameOutput(state, true, false); }
void BM_FrameOutput_Video_1080p(benchmark::State& state) {
  if (findFfmpeg().empty()) {
    state.SkipWithError("ffmpeg not on PATH");
    for (auto _ : state) {
    }
    return;
  }
  runFrameOutput(state, false, true);
}
BENCHMARK(BM_FrameOutput_Png_1080p)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_FrameOutput_Video_1080p)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
