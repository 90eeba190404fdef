// Bytes as an image file through the image: target: only InputError may come out, and every
// density it returns keeps the contract. Each input is written to one temp file per process.
#include "density_check.hpp"

#include <swarm/control/target.hpp>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <unistd.h>

// stb_image compiled here, instrumented, so the decoder gets coverage and ASan checks; its
// definitions take precedence over the uninstrumented copy in libstb.so.
#define STB_IMAGE_IMPLEMENTATION
#include <stb_image.h>

namespace {

struct TempFile {
  std::string path = (std::filesystem::temp_directory_path() /
                      ("swarm_png_fuzz_" + std::to_string(::getpid()) + ".png")).string();
  ~TempFile() { std::remove(path.c_str()); }
};

const std::string& tempPath() {
  static const TempFile file;
  return file.path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::FILE* file = std::fopen(tempPath().c_str(), "wb");
  if (file == nullptr) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, file) != size) std::abort();
  std::fclose(file);
  const swarm::control::Grid grid{16, 12, 1.0, 0.75};
  try {
    swarm::fuzz::checkDensity(grid, swarm::control::makeTargetDensity("image:" + tempPath(), grid, {}, {}));
  } catch (const swarm::InputError&) {
  }
  return 0;
}
