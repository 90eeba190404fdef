// 2-D arrays read from a file: NumPy .npy (float64 or float32, little-endian, C order, 2-D: what
// numpy.save writes) or CSV (one row per line, numbers separated by commas; '#' lines and blank
// lines are skipped). Rows are kept in file order; what a row means (a y row from the smallest y, a
// robot) is the caller's. Every value must be finite. Bad input is an InputError naming the file,
// the row and column or the header field, and the rule.
#pragma once

#include <swarm/common/files.hpp>
#include <swarm/common/text.hpp>
#include <swarm/common/types.hpp>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace swarm {

namespace array_file_detail {

constexpr std::uintmax_t kMaxArrayFileBytes = 512u << 20;

inline std::string at(long long row, long long column) {
  return "row " + std::to_string(row) + ", column " + std::to_string(column);
}

// The value of `key` in the .npy header dict ("{'descr': '<f8', 'fortran_order': False, 'shape': (3, 4), }").
inline std::string headerField(const std::string& header, const std::string& key, const std::string& what) {
  const auto k = header.find("'" + key + "'");
  if (k == std::string::npos) throw InputError(what + ": the .npy header has no '" + key + "' field");
  auto v = header.find(':', k);
  if (v == std::string::npos) throw InputError(what + ": the .npy header's '" + key + "' field has no value");
  ++v;
  while (v < header.size() && header[v] == ' ') ++v;
  std::size_t end = v;
  if (end < header.size() && header[end] == '(') {
    end = header.find(')', end);
    if (end == std::string::npos) throw InputError(what + ": the .npy header's shape is not closed");
    return header.substr(v, end - v + 1);
  }
  while (end < header.size() && header[end] != ',' && header[end] != '}') ++end;
  std::string value = header.substr(v, end - v);
  while (!value.empty() && value.back() == ' ') value.pop_back();
  return value;
}

inline GridField parseNpy(const std::string& bytes, const std::string& what) {
  static const char kMagic[] = "\x93NUMPY";
  if (bytes.size() < 10 || std::memcmp(bytes.data(), kMagic, 6) != 0)
    throw InputError(what + ": not a .npy file (no \\x93NUMPY magic)");
  const int major = static_cast<unsigned char>(bytes[6]);
  std::size_t header_length = 0, header_start = 0;
  if (major == 1) {
    header_length = static_cast<unsigned char>(bytes[8]) | (static_cast<std::size_t>(static_cast<unsigned char>(bytes[9])) << 8);
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) throw InputError(what + ": the .npy header is cut short");
    for (int b = 3; b >= 0; --b) header_length = (header_length << 8) | static_cast<unsigned char>(bytes[8 + b]);
    header_start = 12;
  } else {
    throw InputError(what + ": .npy format version " + std::to_string(major) + " is not supported (1, 2 or 3)");
  }
  if (header_start + header_length > bytes.size()) throw InputError(what + ": the .npy header is cut short");
  const std::string header = bytes.substr(header_start, header_length);
  const std::string descr = headerField(header, "descr", what);
  int item = 0;
  if (descr == "'<f8'" || descr == "'f8'") item = 8;
  else if (descr == "'<f4'" || descr == "'f4'") item = 4;
  else
    throw InputError(what + ": dtype " + descr + " is not supported; allowed: little-endian float64 ('<f8') or float32 ('<f4')");
  if (headerField(header, "fortran_order", what) != "False")
    throw InputError(what + ": the array is in Fortran order; save it in C order (numpy.ascontiguousarray)");
  const std::string shape = headerField(header, "shape", what);
  std::vector<long long> dims;
  for (std::size_t i = 1; i < shape.size();) {
    while (i < shape.size() && (shape[i] == ' ' || shape[i] == ',')) ++i;
    if (i >= shape.size() || shape[i] == ')') break;
    char* end = nullptr;
    const long long d = std::strtoll(shape.c_str() + i, &end, 10);
    if (end == shape.c_str() + i || d < 0) throw InputError(what + ": the .npy shape " + shape + " is malformed");
    dims.push_back(d);
    i = static_cast<std::size_t>(end - shape.c_str());
  }
  if (dims.size() != 2)
    throw InputError(what + ": the array has shape " + shape + "; a 2-D array is needed");
  if (dims[0] == 0 || dims[1] == 0) throw InputError(what + ": the array is empty (shape " + shape + ")");
  const std::size_t data_start = header_start + header_length;
  const auto count = static_cast<std::size_t>(dims[0]) * static_cast<std::size_t>(dims[1]);
  if (bytes.size() - data_start != count * static_cast<std::size_t>(item))
    throw InputError(what + ": shape " + shape + " needs " + std::to_string(count * static_cast<std::size_t>(item)) +
                     " data bytes, the file holds " + std::to_string(bytes.size() - data_start));
  GridField out(dims[0], dims[1]);
  const char* data = bytes.data() + data_start;
  for (std::size_t k = 0; k < count; ++k) {
    double v;
    if (item == 8) {
      std::memcpy(&v, data + 8 * k, 8);
    } else {
      float f;
      std::memcpy(&f, data + 4 * k, 4);
      v = f;
    }
    out.data()[k] = v;
  }
  return out;
}

// What a file that is not CSV text is, from its first bytes ("" if it may be text).
inline std::string binaryKind(const std::string& bytes) {
  if (bytes.rfind("\x93NUMPY", 0) == 0) return "a NumPy .npy array (name it *.npy, or write npy:PATH)";
  if (bytes.rfind("\x89PNG", 0) == 0) return "a PNG image";
  if (bytes.find('\0') != std::string::npos) return "a binary file";
  return "";
}

inline GridField parseCsv(const std::string& text, const std::string& what) {
  if (const std::string kind = binaryKind(text.substr(0, 4096)); !kind.empty())
    throw InputError(what + ": is " + kind + ", not CSV text (rows of comma-separated numbers)");
  std::vector<double> values;
  long long columns = -1, rows = 0, line_number = 0;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    start = end + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') {
      if (end == text.size()) break;
      continue;
    }
    long long column = 0;
    std::size_t p = 0;
    while (true) {
      const std::size_t comma = line.find(',', p);
      const std::string cell = line.substr(p, comma == std::string::npos ? std::string::npos : comma - p);
      char* stop = nullptr;
      const double v = std::strtod(cell.c_str(), &stop);
      const bool only_space = stop != cell.c_str() && std::string(stop).find_first_not_of(" \t") == std::string::npos;
      if (!only_space)
        throw InputError(what + ": line " + std::to_string(line_number) + " (" + at(rows, column) + "): '" +
                         printableText(cell, 40) + "' is not a number");
      values.push_back(v);
      ++column;
      if (comma == std::string::npos) break;
      p = comma + 1;
    }
    if (columns >= 0 && column != columns)
      throw InputError(what + ": line " + std::to_string(line_number) + " has " + std::to_string(column) +
                       " values, the first row " + std::to_string(columns) + "; every row needs the same count");
    columns = column;
    ++rows;
    if (end == text.size()) break;
  }
  if (rows == 0) throw InputError(what + ": no rows of numbers");
  GridField out(rows, columns);
  std::memcpy(out.data(), values.data(), sizeof(double) * values.size());
  return out;
}

}  // namespace array_file_detail

enum class ArrayFormat { ByExtension, Npy, Csv };

// Reads PATH (ByExtension: .npy when its name ends in ".npy", else CSV); `what` starts every
// message (e.g. "target 'npy:a.npy'").
inline GridField readArrayFile(const std::string& path, const std::string& what,
                               ArrayFormat format = ArrayFormat::ByExtension) {
  const std::string bytes =
      readRegularFileOrThrow(path, what + ": file", array_file_detail::kMaxArrayFileBytes);
  if (bytes.empty()) throw InputError(what + ": file '" + path + "' is empty (zero size)");
  const bool npy = format == ArrayFormat::Npy ||
                   (format == ArrayFormat::ByExtension && path.size() >= 4 && path.compare(path.size() - 4, 4, ".npy") == 0);
  GridField out = npy ? array_file_detail::parseNpy(bytes, what) : array_file_detail::parseCsv(bytes, what);
  for (Eigen::Index r = 0; r < out.rows(); ++r)
    for (Eigen::Index c = 0; c < out.cols(); ++c)
      if (!std::isfinite(out(r, c)))
        throw InputError(what + ": " + array_file_detail::at(r, c) + " is not finite (" + std::to_string(out(r, c)) + ")");
  return out;
}

}  // namespace swarm
