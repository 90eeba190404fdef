#include "swarm/render/svg.hpp"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <utility>

#include "raster.hpp"
#include "swarm/render/png_writer.hpp"

namespace swarm::render {
namespace {

// DejaVu Sans: the raster text's size is the ascent-to-descent height (1901 + 483 of 2048 units a
// em), and its anchor the middle of the capitals, 0.31 size above the baseline.
constexpr double kEmPerSize = 2048.0 / 2384.0;
constexpr double kBaselineBelowAnchor = 0.31;

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  std::string s = buf;
  // 12.50 -> 12.5, 3.00 -> 3: shorter files, same picture.
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s == "-0" ? "0" : s;
}

std::string color(Rgb c) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", c.r, c.g, c.b);
  return buf;
}

std::string escape(const std::string& text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default:
        if (static_cast<unsigned char>(c) >= 0x20 || c == '\t') out += c;
    }
  }
  return out;
}

std::string pngDataUri(const Image& image) {
  std::vector<std::uint8_t> bytes;
  encodePng(image, bytes);
  return "data:image/png;base64," + base64(bytes.data(), bytes.size());
}

void appendImage(std::string& svg, const Viewport& rect, const Image& image, bool pixelated) {
  const std::string uri = pngDataUri(image);
  svg += "<image x=\"" + number(rect.x) + "\" y=\"" + number(rect.y) + "\" width=\"" + number(rect.width) +
         "\" height=\"" + number(rect.height) + "\" preserveAspectRatio=\"none\"" +
         (pixelated ? " image-rendering=\"pixelated\" style=\"image-rendering:pixelated\"" : "") + " href=\"" + uri +
         "\" xlink:href=\"" + uri + "\"/>\n";
}

void appendText(std::string& svg, const TextItem& t) {
  const char* anchor = t.align == TextItem::Align::Left ? "start" : t.align == TextItem::Align::Center ? "middle" : "end";
  const double baseline = kBaselineBelowAnchor * t.size_px;
  svg += "<text x=\"" + number(t.x) + "\" y=\"" + number(t.y + baseline) + "\" font-size=\"" +
         number(kEmPerSize * t.size_px) + "\" text-anchor=\"" + anchor + "\" fill=\"" + color(t.color) + "\"";
  if (t.rotation_deg == 90) svg += " transform=\"rotate(-90 " + number(t.x) + " " + number(t.y) + ")\"";
  svg += ">" + escape(t.text) + "</text>\n";
}

}  // namespace

std::string base64(const unsigned char* data, std::size_t size) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  for (std::size_t i = 0; i < size; i += 3) {
    const unsigned v = (static_cast<unsigned>(data[i]) << 16) | (i + 1 < size ? static_cast<unsigned>(data[i + 1]) << 8 : 0u) |
                       (i + 2 < size ? static_cast<unsigned>(data[i + 2]) : 0u);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < size ? kAlphabet[(v >> 6) & 63] : '=';
    out += i + 2 < size ? kAlphabet[v & 63] : '=';
  }
  return out;
}

std::string sceneToSvg(const Scene& scene, const SvgOptions& options) {
  std::string svg;
  svg.reserve(1 << 16);
  svg += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  svg += "<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:xlink=\"http://www.w3.org/1999/xlink\" width=\"" +
         std::to_string(scene.width) + "\" height=\"" + std::to_string(scene.height) + "\" viewBox=\"0 0 " +
         std::to_string(scene.width) + " " + std::to_string(scene.height) +
         "\" font-family=\"DejaVu Sans, Bitstream Vera Sans, Verdana, sans-serif\">\n";
  svg += "<rect width=\"100%\" height=\"100%\" fill=\"" + color(scene.background) + "\"/>\n";
  if (scene.discs.size() > options.max_vector_discs) {
    // Too many robots for a sensible vector file: the picture as the PNG has it, the text on top.
    Scene pixels = scene;
    pixels.texts.clear();
    appendImage(svg, {0, 0, scene.width, scene.height}, rasterizeScene(pixels), false);
    for (const auto& t : scene.texts) appendText(svg, t);
    return svg + "</svg>\n";
  }
  for (const auto& r : scene.rects)
    svg += "<rect x=\"" + number(r.rect.x) + "\" y=\"" + number(r.rect.y) + "\" width=\"" + number(r.rect.width) +
           "\" height=\"" + number(r.rect.height) + "\" fill=\"" + color(r.color) + "\"/>\n";
  for (const auto& h : scene.heat_maps) {
    if (h.nx <= 0 || h.ny <= 0 || h.cells.size() != static_cast<std::size_t>(h.nx) * h.ny) continue;
    Image cells;
    cells.resize(h.nx, h.ny);
    for (std::size_t i = 0; i < h.cells.size(); ++i) {
      cells.rgb[3 * i] = h.cells[i].r;
      cells.rgb[3 * i + 1] = h.cells[i].g;
      cells.rgb[3 * i + 2] = h.cells[i].b;
    }
    appendImage(svg, h.rect, cells, true);
  }
  for (const auto& band : scene.bands) {
    const float* s = scene.band_samples.data() + 3 * static_cast<std::size_t>(band.first);
    svg += "<polygon points=\"";
    for (int i = 0; i < band.count; ++i) svg += number(s[3 * i]) + "," + number(s[3 * i + 2]) + " ";
    for (int i = band.count - 1; i >= 0; --i) svg += number(s[3 * i]) + "," + number(s[3 * i + 1]) + " ";
    svg += "\" fill=\"" + color(band.color) + "\" fill-opacity=\"" + number(band.alpha) + "\"/>\n";
  }
  for (const auto& t : scene.triangles)
    svg += "<polygon points=\"" + number(t.x[0]) + "," + number(t.y[0]) + " " + number(t.x[1]) + "," + number(t.y[1]) +
           " " + number(t.x[2]) + "," + number(t.y[2]) + "\" fill=\"" + color(t.color) + "\"/>\n";
  for (const auto& polygon : scene.polygons) {
    svg += "<polygon points=\"";
    for (int i = 0; i < polygon.count; ++i) {
      const float* p = scene.polygon_points.data() + 2 * static_cast<std::size_t>(polygon.first + i);
      svg += number(p[0]) + "," + number(p[1]) + (i + 1 < polygon.count ? " " : "");
    }
    svg += "\" fill=\"" + color(polygon.color) + "\"/>\n";
  }
  for (const auto& line : scene.polylines) {
    if (line.count < 2) continue;
    svg += "<polyline points=\"";
    for (int i = 0; i < line.count; ++i) {
      const float* p = scene.points.data() + 2 * static_cast<std::size_t>(line.first + i);
      svg += number(p[0]) + "," + number(p[1]) + (i + 1 < line.count ? " " : "");
    }
    svg += "\" fill=\"none\" stroke=\"" + color(line.color) + "\" stroke-width=\"" + number(line.width) +
           "\" stroke-linecap=\"round\" stroke-linejoin=\"round\"";
    if (line.dash_px > 0 && line.gap_px > 0)
      svg += " stroke-dasharray=\"" + number(line.dash_px) + " " + number(line.gap_px) + "\"";
    svg += "/>\n";
  }
  for (const auto& d : scene.discs)
    svg += "<circle cx=\"" + number(d.cx) + "\" cy=\"" + number(d.cy) + "\" r=\"" + number(d.radius) + "\" fill=\"" +
           color(d.color) + "\"/>\n";
  for (const auto& m : scene.markers) {
    const double r = 0.5 * m.size, x = m.cx, y = m.cy;
    const std::string fill = "\" fill=\"" + color(m.color) + "\"/>\n";
    switch (m.shape) {
      case MarkerShape::Circle:
        svg += "<circle cx=\"" + number(x) + "\" cy=\"" + number(y) + "\" r=\"" + number(r) + fill;
        break;
      case MarkerShape::Square:
        svg += "<rect x=\"" + number(x - r) + "\" y=\"" + number(y - r) + "\" width=\"" + number(2 * r) + "\" height=\"" +
               number(2 * r) + fill;
        break;
      case MarkerShape::Diamond:
        svg += "<polygon points=\"" + number(x - r) + "," + number(y) + " " + number(x) + "," + number(y - r) + " " +
               number(x + r) + "," + number(y) + " " + number(x) + "," + number(y + r) + fill;
        break;
      case MarkerShape::TriangleUp:
        svg += "<polygon points=\"" + number(x - r) + "," + number(y + 0.8 * r) + " " + number(x + r) + "," +
               number(y + 0.8 * r) + " " + number(x) + "," + number(y - r) + fill;
        break;
      case MarkerShape::TriangleDown:
        svg += "<polygon points=\"" + number(x - r) + "," + number(y - 0.8 * r) + " " + number(x + r) + "," +
               number(y - 0.8 * r) + " " + number(x) + "," + number(y + r) + fill;
        break;
      case MarkerShape::Plus:
        for (const auto& [hx, hy] : {std::pair{r, r / 3}, std::pair{r / 3, r}})  // the two arms
          svg += "<rect x=\"" + number(x - hx) + "\" y=\"" + number(y - hy) + "\" width=\"" + number(2 * hx) +
                 "\" height=\"" + number(2 * hy) + fill;
        break;
    }
  }
  for (const auto& t : scene.texts) appendText(svg, t);
  return svg + "</svg>\n";
}

void writeSvg(const std::string& path, const Scene& scene, const SvgOptions& options) {
  const std::string text = sceneToSvg(scene, options);
  static std::atomic<unsigned> counter{0};
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  std::FILE* file = std::fopen(tmp.c_str(), "wb");
  if (file == nullptr) throw std::runtime_error("writeSvg: cannot create '" + path + "': " + std::strerror(errno));
  const bool written = std::fwrite(text.data(), 1, text.size(), file) == text.size();
  const bool closed = std::fclose(file) == 0;
  if (!written || !closed || std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw std::runtime_error("writeSvg: cannot write '" + path + "': " + std::strerror(err));
  }
}

}  // namespace swarm::render
