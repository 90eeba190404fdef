// Reading a whole file, the one way every layer does it: only a regular file (not a directory, a
// FIFO or a device such as /dev/zero), at most max_bytes (checked before reading and while
// reading, so a file that grows cannot run the process out of memory).
#pragma once

#include <swarm/common/types.hpp>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <sys/stat.h>

namespace swarm {

struct FileRead {
  enum class Status { Ok, Missing, Directory, NotRegular, TooLarge, Unreadable };
  Status status = Status::Ok;
  std::string bytes;
  std::string error;  // strerror for Unreadable

  bool ok() const { return status == Status::Ok; }
  // What is wrong, for a message "<what> '<path>': <problem>".
  std::string problem(std::uintmax_t max_bytes) const {
    switch (status) {
      case Status::Ok: return "";
      case Status::Missing: return "not found (cannot be opened)";
      case Status::Directory: return "is a directory, not a file";
      case Status::NotRegular: return "is not a regular file (a device, FIFO or socket cannot be read whole)";
      case Status::TooLarge: return "is larger than the " + std::to_string(max_bytes) + " bytes allowed";
      case Status::Unreadable: return "cannot be opened: " + error;
    }
    return "";
  }
};

inline constexpr std::uintmax_t kNoFileLimit = std::numeric_limits<std::uintmax_t>::max();

// The checks alone, before anything is read: status Ok and *size set for a regular file of at most max_bytes.
inline FileRead inspectRegularFile(const std::string& path, std::uintmax_t max_bytes, std::uintmax_t* size) {
  FileRead result;
  struct stat info {};
  if (::stat(path.c_str(), &info) != 0) {
    result.status = errno == ENOENT || errno == ENOTDIR ? FileRead::Status::Missing : FileRead::Status::Unreadable;
    result.error = std::strerror(errno);
    return result;
  }
  if (S_ISDIR(info.st_mode)) return FileRead{FileRead::Status::Directory, {}, {}};
  if (!S_ISREG(info.st_mode)) return FileRead{FileRead::Status::NotRegular, {}, {}};
  if (static_cast<std::uintmax_t>(info.st_size) > max_bytes) return FileRead{FileRead::Status::TooLarge, {}, {}};
  if (size != nullptr) *size = static_cast<std::uintmax_t>(info.st_size);
  return result;
}

inline FileRead readRegularFile(const std::string& path, std::uintmax_t max_bytes = kNoFileLimit) {
  std::uintmax_t size = 0;
  FileRead result = inspectRegularFile(path, max_bytes, &size);
  if (!result.ok()) return result;
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) return FileRead{FileRead::Status::Unreadable, {}, std::strerror(errno)};
  result.bytes.resize(static_cast<std::size_t>(size));
  std::size_t got = result.bytes.empty() ? 0 : std::fread(result.bytes.data(), 1, result.bytes.size(), file);
  // The file may have changed since stat: read what is there now, within the bound.
  char more[4096];
  for (std::size_t n = 0; (n = std::fread(more, 1, sizeof more, file)) > 0;) {
    if (got + n > max_bytes) {
      std::fclose(file);
      return FileRead{FileRead::Status::TooLarge, {}, {}};
    }
    result.bytes.resize(got);
    result.bytes.append(more, n);
    got += n;
  }
  const bool failed = std::ferror(file) != 0;
  std::fclose(file);
  if (failed) return FileRead{FileRead::Status::Unreadable, {}, "read error"};
  result.bytes.resize(got);
  return result;
}

// The file's bytes, or InputError("<what> '<path>': <problem>").
inline std::string readRegularFileOrThrow(const std::string& path, const std::string& what,
                                          std::uintmax_t max_bytes = kNoFileLimit) {
  FileRead read = readRegularFile(path, max_bytes);
  if (!read.ok()) throw InputError(what + " '" + path + "': " + read.problem(max_bytes));
  return std::move(read.bytes);
}

}  // namespace swarm
