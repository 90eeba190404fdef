#include "swarm/render/png_writer.hpp"

#include <fcntl.h>
#include <unistd.h>
#include <zlib.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace swarm::render {
namespace {

// One deflate stream per thread: deflateReset is much cheaper than deflateInit's allocations per frame.
struct Deflater {
  z_stream stream{};
  std::vector<std::uint8_t> filtered;  // filter byte + row, per row
  Deflater() {
    // Level 1 with the Up filter: rendered frames are large flat areas, which this already shrinks
    // ~20-50x; higher levels cost several times the time for a few percent.
    if (deflateInit2(&stream, 1, Z_DEFLATED, 15, 9, Z_DEFAULT_STRATEGY) != Z_OK)
      throw std::runtime_error("encodePng: deflateInit2 failed");
  }
  ~Deflater() { deflateEnd(&stream); }
  Deflater(const Deflater&) = delete;
  Deflater& operator=(const Deflater&) = delete;
};

void putU32(std::vector<std::uint8_t>& out, std::size_t at, std::uint32_t v) {
  out[at] = static_cast<std::uint8_t>(v >> 24);
  out[at + 1] = static_cast<std::uint8_t>(v >> 16);
  out[at + 2] = static_cast<std::uint8_t>(v >> 8);
  out[at + 3] = static_cast<std::uint8_t>(v);
}

// Closes the chunk begun at `start` (its data fills the rest of `out`): length and CRC.
void finishChunk(std::vector<std::uint8_t>& out, std::size_t start) {
  const std::size_t length = out.size() - start - 8;
  putU32(out, start, static_cast<std::uint32_t>(length));
  const uLong crc = crc32(0, out.data() + start + 4, static_cast<uInt>(length + 4));
  out.resize(out.size() + 4);
  putU32(out, out.size() - 4, static_cast<std::uint32_t>(crc));
}

std::size_t beginChunk(std::vector<std::uint8_t>& out, const char type[4]) {
  const std::size_t start = out.size();
  out.resize(start + 8);
  std::memcpy(out.data() + start + 4, type, 4);
  return start;
}

void writeAll(int fd, const std::uint8_t* data, std::size_t size, const std::string& path) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error("writePng: cannot write '" + path + "': " + std::strerror(errno));
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
}

}  // namespace

void encodePng(const Image& image, std::vector<std::uint8_t>& out) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 3)
    throw std::invalid_argument("encodePng: image size " + std::to_string(image.width) + "x" +
                                std::to_string(image.height) + " does not match its buffer");
  thread_local Deflater deflater;
  const std::size_t row_bytes = static_cast<std::size_t>(image.width) * 3;
  const auto height = static_cast<std::size_t>(image.height);

  // Up filter: each byte minus the byte above (row 0 has a zero row above, so it is stored raw).
  auto& filtered = deflater.filtered;
  filtered.resize(height * (row_bytes + 1));
  const std::uint8_t* src = image.rgb.data();
  for (std::size_t y = 0; y < height; ++y) {
    std::uint8_t* dst = filtered.data() + y * (row_bytes + 1);
    const std::uint8_t* row = src + y * row_bytes;
    dst[0] = 2;
    if (y == 0) {
      std::memcpy(dst + 1, row, row_bytes);
    } else {
      const std::uint8_t* above = row - row_bytes;
      for (std::size_t i = 0; i < row_bytes; ++i) dst[1 + i] = static_cast<std::uint8_t>(row[i] - above[i]);
    }
  }

  static constexpr std::uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  out.resize(8);
  std::memcpy(out.data(), kSignature, 8);

  std::size_t chunk = beginChunk(out, "IHDR");
  out.resize(out.size() + 13);
  putU32(out, chunk + 8, static_cast<std::uint32_t>(image.width));
  putU32(out, chunk + 12, static_cast<std::uint32_t>(image.height));
  out[chunk + 16] = 8;  // bit depth
  out[chunk + 17] = 2;  // colour type: truecolour
  out[chunk + 18] = 0;  // deflate
  out[chunk + 19] = 0;  // adaptive filtering
  out[chunk + 20] = 0;  // no interlace
  finishChunk(out, chunk);

  chunk = beginChunk(out, "IDAT");
  z_stream& zs = deflater.stream;
  deflateReset(&zs);
  const std::size_t bound = deflateBound(&zs, static_cast<uLong>(filtered.size()));
  out.resize(chunk + 8 + bound);
  zs.next_in = filtered.data();
  zs.avail_in = static_cast<uInt>(filtered.size());
  zs.next_out = out.data() + chunk + 8;
  zs.avail_out = static_cast<uInt>(bound);
  if (deflate(&zs, Z_FINISH) != Z_STREAM_END) throw std::runtime_error("encodePng: deflate failed");
  out.resize(chunk + 8 + zs.total_out);
  finishChunk(out, chunk);

  chunk = beginChunk(out, "IEND");
  finishChunk(out, chunk);
}

void writePng(const std::string& path, const Image& image) {
  thread_local std::vector<std::uint8_t> encoded;
  encodePng(image, encoded);

  static std::atomic<unsigned> counter{0};
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("writePng: cannot create '" + path + "': " + std::strerror(errno));
  try {
    writeAll(fd, encoded.data(), encoded.size(), path);
  } catch (...) {
    ::close(fd);
    ::unlink(tmp.c_str());
    throw;
  }
  if (::close(fd) != 0 || std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw std::runtime_error("writePng: cannot write '" + path + "': " + std::strerror(err));
  }
}

}  // namespace swarm::render
