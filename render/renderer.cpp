#include "swarm/render/renderer.hpp"

#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>
#include <GL/gl.h>
#include <GL/glext.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "raster.hpp"

namespace swarm::render {
namespace {

// Pixel coordinates (y down) straight to clip space with y NOT flipped: GL's row 0 (bottom) then holds
// the picture's top row, so glReadPixels yields Image rows top-first without a flip pass.
constexpr const char* kPixelToClip = R"(
vec4 pixelToClip(vec2 p) { return vec4(p.x / uSize.x * 2.0 - 1.0, p.y / uSize.y * 2.0 - 1.0, 0.0, 1.0); }
)";

constexpr const char* kTriangleVs = R"(
layout(location = 0) in vec2 aPos;
layout(location = 1) in vec4 aColor;
out vec4 vColor;
void main() { vColor = aColor; gl_Position = pixelToClip(aPos); }
)";
constexpr const char* kTriangleFs = R"(
in vec4 vColor;
out vec4 fragColor;
void main() { fragColor = vColor; }
)";

// Discs: one instanced quad per disc; the fragment shader keeps what lies inside the radius, with a one
// pixel wide anti-aliased edge.
constexpr const char* kDiscVs = R"(
layout(location = 0) in vec2 aCorner;
layout(location = 1) in vec3 aDisc;   // centre x, centre y, radius (pixels)
layout(location = 2) in vec3 aColor;
out vec2 vLocal;
out vec3 vColor;
flat out float vRadius;
void main() {
  float extent = aDisc.z + 1.0;
  vLocal = aCorner * extent;
  vColor = aColor;
  vRadius = aDisc.z;
  gl_Position = pixelToClip(aDisc.xy + vLocal);
}
)";
constexpr const char* kDiscFs = R"(
in vec2 vLocal;
in vec3 vColor;
flat in float vRadius;
out vec4 fragColor;
void main() {
  float alpha = clamp(vRadius + 0.5 - length(vLocal), 0.0, 1.0);
  if (alpha <= 0.0) discard;
  fragColor = vec4(vColor, alpha);
}
)";

constexpr const char* kHeatVs = R"(
uniform vec4 uRect;  // x, y, width, height (pixels)
out vec2 vUv;
void main() {
  vec2 corner = vec2(float(gl_VertexID & 1), float((gl_VertexID >> 1) & 1));
  vUv = corner;  // v = 0 at the rect's top = texture row 0 = HeatMap row 0
  gl_Position = pixelToClip(uRect.xy + corner * uRect.zw);
}
)";
constexpr const char* kHeatFs = R"(
uniform sampler2D uCells;
in vec2 vUv;
out vec4 fragColor;
void main() { fragColor = vec4(texture(uCells, vUv).rgb, 1.0); }
)";

struct Vertex {
  float x, y;
  std::uint8_t r, g, b, a;
};
struct DiscInstance {
  float cx, cy, radius;
  std::uint8_t r, g, b, pad;
};

GLuint compile(GLenum type, const char* body, bool uses_size) {
  const std::string src = std::string("#version 330 core\n") + (uses_size ? "uniform vec2 uSize;\n" : "") +
                          (uses_size ? kPixelToClip : "") + body;
  const GLuint shader = glCreateShader(type);
  const char* text = src.c_str();
  glShaderSource(shader, 1, &text, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetShaderInfoLog(shader, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("Renderer: shader compile failed: ") + log);
  }
  return shader;
}

GLuint link(const char* vs, const char* fs) {
  const GLuint program = glCreateProgram();
  const GLuint v = compile(GL_VERTEX_SHADER, vs, true), f = compile(GL_FRAGMENT_SHADER, fs, false);
  glAttachShader(program, v);
  glAttachShader(program, f);
  glLinkProgram(program);
  glDeleteShader(v);
  glDeleteShader(f);
  GLint ok = 0;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetProgramInfoLog(program, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("Renderer: shader link failed: ") + log);
  }
  return program;
}

// Uploads `bytes` into `buffer`, growing it only when needed (no reallocation per frame).
void upload(GLuint buffer, GLsizeiptr& capacity, const void* data, GLsizeiptr bytes) {
  glBindBuffer(GL_ARRAY_BUFFER, buffer);
  if (bytes > capacity) {
    capacity = bytes * 2;
    glBufferData(GL_ARRAY_BUFFER, capacity, nullptr, GL_STREAM_DRAW);
  }
  if (bytes > 0) glBufferSubData(GL_ARRAY_BUFFER, 0, bytes, data);
}

}  // namespace

struct Renderer::Impl {
  int width = 0, height = 0;
  OSMesaContext context = nullptr;
  std::vector<std::uint8_t> osmesa_buffer;  // OSMesa needs a default framebuffer; we draw into FBOs
  GLuint msaa_fbo = 0, msaa_rb = 0, resolve_fbo = 0, resolve_rb = 0;
  GLuint triangle_program = 0, disc_program = 0, heat_program = 0;
  GLuint triangle_vao = 0, disc_vao = 0, empty_vao = 0;
  GLuint triangle_vbo = 0, corner_vbo = 0, disc_vbo = 0, heat_texture = 0;
  GLsizeiptr triangle_capacity = 0, disc_capacity = 0;
  GLint heat_rect_loc = -1;
  int samples = 0;
  Scene scene;
  std::vector<Vertex> vertices;
  std::vector<DiscInstance> instances;
  Image image;

  Impl(int w, int h, int msaa) : width(w), height(h), samples(msaa) {
    if (w <= 0 || h <= 0 || w > 16384 || h > 16384)
      throw std::invalid_argument("Renderer: size " + std::to_string(w) + "x" + std::to_string(h) +
                                  " is outside 1..16384");
    Font::shared();  // fail now, not on the first frame, if the font is missing
    const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 0, OSMESA_STENCIL_BITS, 0,
                           OSMESA_ACCUM_BITS, 0, OSMESA_PROFILE, OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION, 3, OSMESA_CONTEXT_MINOR_VERSION, 3, 0};
    context = OSMesaCreateContextAttribs(attribs, nullptr);
    if (!context)
      throw std::runtime_error(
          "Renderer: OSMesaCreateContextAttribs failed to create an OpenGL 3.3 core context (is Mesa's "
          "libOSMesa with llvmpipe installed?)");
    osmesa_buffer.resize(4);
    try {
      makeCurrent(1, 1);
      setup();
    } catch (...) {
      OSMesaDestroyContext(context);  // the destructor does not run for a half-built Impl
      throw;
    }
    image.resize(w, h);
  }

  ~Impl() {
    if (!context) return;
    if (OSMesaGetCurrentContext() == context) {
      glDeleteFramebuffers(1, &msaa_fbo);
      glDeleteFramebuffers(1, &resolve_fbo);
      GLuint rbs[] = {msaa_rb, resolve_rb};
      glDeleteRenderbuffers(2, rbs);
      GLuint buffers[] = {triangle_vbo, corner_vbo, disc_vbo};
      glDeleteBuffers(3, buffers);
      GLuint vaos[] = {triangle_vao, disc_vao, empty_vao};
      glDeleteVertexArrays(3, vaos);
      glDeleteTextures(1, &heat_texture);
      glDeleteProgram(triangle_program);
      glDeleteProgram(disc_program);
      glDeleteProgram(heat_program);
    }
    OSMesaDestroyContext(context);
  }

  void makeCurrent(int w, int h) {
    if (!OSMesaMakeCurrent(context, osmesa_buffer.data(), GL_UNSIGNED_BYTE, w, h))
      throw std::runtime_error("Renderer: OSMesaMakeCurrent failed");
  }

  bool createTargets(int s) {
    glGenRenderbuffers(1, &msaa_rb);
    glBindRenderbuffer(GL_RENDERBUFFER, msaa_rb);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, s, GL_RGBA8, width, height);
    glGenFramebuffers(1, &msaa_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, msaa_fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, msaa_rb);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE) return true;
    glDeleteFramebuffers(1, &msaa_fbo);
    glDeleteRenderbuffers(1, &msaa_rb);
    return false;
  }

  void setup() {
    GLint major = 0, minor = 0;
    glGetIntegerv(GL_MAJOR_VERSION, &major);
    glGetIntegerv(GL_MINOR_VERSION, &minor);
    if (major * 10 + minor < 33)
      throw std::runtime_error("Renderer: got OpenGL " + std::to_string(major) + "." + std::to_string(minor) +
                               ", need >= 3.3 core");
    // MSAA smooths the triangle edges (lines, arrows, polygons); discs are anti-aliased in the shader.
    if (const char* env = std::getenv("SWARM_RENDER_MSAA"); env && *env) samples = std::atoi(env);
    GLint max_samples = 1;
    glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
    samples = std::clamp(samples, 0, static_cast<int>(max_samples));
    if (!createTargets(samples) && !createTargets(samples = 0))
      throw std::runtime_error("Renderer: cannot create a framebuffer of " + std::to_string(width) + "x" +
                               std::to_string(height));
    glGenRenderbuffers(1, &resolve_rb);
    glBindRenderbuffer(GL_RENDERBUFFER, resolve_rb);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    glGenFramebuffers(1, &resolve_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, resolve_fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, resolve_rb);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw std::runtime_error("Renderer: resolve framebuffer incomplete");

    triangle_program = link(kTriangleVs, kTriangleFs);
    disc_program = link(kDiscVs, kDiscFs);
    heat_program = link(kHeatVs, kHeatFs);
    heat_rect_loc = glGetUniformLocation(heat_program, "uRect");
    for (GLuint p : {triangle_program, disc_program, heat_program}) {
      glUseProgram(p);
      glUniform2f(glGetUniformLocation(p, "uSize"), static_cast<float>(width), static_cast<float>(height));
    }
    glUseProgram(heat_program);
    glUniform1i(glGetUniformLocation(heat_program, "uCells"), 0);

    glGenVertexArrays(1, &triangle_vao);
    glGenBuffers(1, &triangle_vbo);
    glBindVertexArray(triangle_vao);
    glBindBuffer(GL_ARRAY_BUFFER, triangle_vbo);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, sizeof(Vertex), nullptr);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 4, GL_UNSIGNED_BYTE, GL_TRUE, sizeof(Vertex),
                          reinterpret_cast<const void*>(offsetof(Vertex, r)));

    glGenVertexArrays(1, &disc_vao);
    glBindVertexArray(disc_vao);
    glGenBuffers(1, &corner_vbo);
    glBindBuffer(GL_ARRAY_BUFFER, corner_vbo);
    const float corners[] = {-1, -1, 1, -1, -1, 1, 1, 1};
    glBufferData(GL_ARRAY_BUFFER, sizeof corners, corners, GL_STATIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 0, nullptr);
    glGenBuffers(1, &disc_vbo);
    glBindBuffer(GL_ARRAY_BUFFER, disc_vbo);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, sizeof(DiscInstance), nullptr);
    glVertexAttribDivisor(1, 1);
    glEnableVertexAttribArray(2);
    glVertexAttribPointer(2, 3, GL_UNSIGNED_BYTE, GL_TRUE, sizeof(DiscInstance),
                          reinterpret_cast<const void*>(offsetof(DiscInstance, r)));
    glVertexAttribDivisor(2, 1);

    glGenVertexArrays(1, &empty_vao);
    glGenTextures(1, &heat_texture);
    glBindTexture(GL_TEXTURE_2D, heat_texture);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glBindVertexArray(0);
    if (const GLenum err = glGetError(); err != GL_NO_ERROR)
      throw std::runtime_error("Renderer: OpenGL error " + std::to_string(err) + " during setup");
  }

  void pushQuad(const Viewport& v, Rgb c) {
    const float x0 = static_cast<float>(v.x), y0 = static_cast<float>(v.y);
    const float x1 = x0 + static_cast<float>(v.width), y1 = y0 + static_cast<float>(v.height);
    for (auto [x, y] : {std::pair{x0, y0}, {x1, y0}, {x1, y1}, {x0, y0}, {x1, y1}, {x0, y1}})
      vertices.push_back({x, y, c.r, c.g, c.b, 255});
  }
  void pushTriangle(float x0, float y0, float x1, float y1, float x2, float y2, Rgb c, std::uint8_t alpha = 255) {
    vertices.push_back({x0, y0, c.r, c.g, c.b, alpha});
    vertices.push_back({x1, y1, c.r, c.g, c.b, alpha});
    vertices.push_back({x2, y2, c.r, c.g, c.b, alpha});
  }
  // A segment as a quad, extended by half its width at both ends so that the pieces of a polyline
  // overlap at their joints.
  void pushSegment(float x0, float y0, float x1, float y1, float w, Rgb c) {
    const float dx = x1 - x0, dy = y1 - y0, len = std::hypot(dx, dy);
    if (len <= 0) return;
    const float ux = dx / len * w * 0.5f, uy = dy / len * w * 0.5f;
    const float ax = x0 - ux, ay = y0 - uy, bx = x1 + ux, by = y1 + uy;
    pushTriangle(ax - uy, ay + ux, bx - uy, by + ux, bx + uy, by - ux, c);
    pushTriangle(ax - uy, ay + ux, bx + uy, by - ux, ax + uy, ay - ux, c);
  }
  void pushMarker(const Marker& m) {
    const float r = 0.5f * m.size, cx = m.cx, cy = m.cy;
    switch (m.shape) {
      case MarkerShape::Circle:
        instances.push_back({cx, cy, r, m.color.r, m.color.g, m.color.b, 0});
        break;
      case MarkerShape::Square:
        pushTriangle(cx - r, cy - r, cx + r, cy - r, cx + r, cy + r, m.color);
        pushTriangle(cx - r, cy - r, cx + r, cy + r, cx - r, cy + r, m.color);
        break;
      case MarkerShape::Diamond:
        pushTriangle(cx - r, cy, cx, cy - r, cx + r, cy, m.color);
        pushTriangle(cx - r, cy, cx + r, cy, cx, cy + r, m.color);
        break;
      case MarkerShape::TriangleUp: pushTriangle(cx - r, cy + 0.8f * r, cx + r, cy + 0.8f * r, cx, cy - r, m.color); break;
      case MarkerShape::TriangleDown: pushTriangle(cx - r, cy - 0.8f * r, cx + r, cy - 0.8f * r, cx, cy + r, m.color); break;
      case MarkerShape::Plus: {
        const float a = r / 3.0f;  // the two arms, as two triangles each
        pushTriangle(cx - r, cy - a, cx + r, cy - a, cx + r, cy + a, m.color);
        pushTriangle(cx - r, cy - a, cx + r, cy + a, cx - r, cy + a, m.color);
        pushTriangle(cx - a, cy - r, cx + a, cy - r, cx + a, cy + r, m.color);
        pushTriangle(cx - a, cy - r, cx + a, cy + r, cx - a, cy + r, m.color);
        break;
      }
    }
  }
  void drawTriangles(GLint first, GLsizei count) {
    if (count <= 0) return;
    glUseProgram(triangle_program);
    glBindVertexArray(triangle_vao);
    glDrawArrays(GL_TRIANGLES, first, count);
  }
  void drawDiscs(std::size_t first, std::size_t count) {
    if (count == 0) return;
    glUseProgram(disc_program);
    glBindVertexArray(disc_vao);
    glBindBuffer(GL_ARRAY_BUFFER, disc_vbo);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, sizeof(DiscInstance),
                          reinterpret_cast<const void*>(first * sizeof(DiscInstance)));
    glVertexAttribPointer(2, 3, GL_UNSIGNED_BYTE, GL_TRUE, sizeof(DiscInstance),
                          reinterpret_cast<const void*>(first * sizeof(DiscInstance) + offsetof(DiscInstance, r)));
    glDrawArraysInstanced(GL_TRIANGLE_STRIP, 0, 4, static_cast<GLsizei>(count));
  }

  const Image& draw(const Scene& s) {
    if (s.width != width || s.height != height)
      throw std::invalid_argument("Renderer: scene is " + std::to_string(s.width) + "x" +
                                  std::to_string(s.height) + " but the renderer is " + std::to_string(width) +
                                  "x" + std::to_string(height));
    makeCurrent(1, 1);  // another Renderer on this thread may have been current
    glBindFramebuffer(GL_FRAMEBUFFER, msaa_fbo);
    glViewport(0, 0, width, height);
    glClearColor(s.background.r / 255.0f, s.background.g / 255.0f, s.background.b / 255.0f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT);
    glDisable(GL_DEPTH_TEST);
    glEnable(GL_BLEND);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);

    // One vertex buffer in drawing order: rects, (heat maps), bands, triangles, polylines, (discs),
    // markers; and one instance buffer: discs, then circle markers.
    vertices.clear();
    for (const auto& r : s.rects) pushQuad(r.rect, r.color);
    const auto rect_end = static_cast<GLsizei>(vertices.size());
    for (const auto& band : s.bands) {
      const float* p = s.band_samples.data() + 3 * static_cast<std::size_t>(band.first);
      const auto alpha = static_cast<std::uint8_t>(std::lround(std::clamp(band.alpha, 0.0f, 1.0f) * 255));
      for (int i = 0; i + 1 < band.count; ++i) {
        const float xa = p[3 * i], la = p[3 * i + 1], ha = p[3 * i + 2], xb = p[3 * i + 3], lb = p[3 * i + 4], hb = p[3 * i + 5];
        pushTriangle(xa, la, xb, lb, xb, hb, band.color, alpha);
        pushTriangle(xa, la, xb, hb, xa, ha, band.color, alpha);
      }
    }
    for (const auto& t : s.triangles) pushTriangle(t.x[0], t.y[0], t.x[1], t.y[1], t.x[2], t.y[2], t.color);
    for (const auto& polygon : s.polygons) {  // convex: a fan is exact
      const float* p = s.polygon_points.data() + 2 * static_cast<std::size_t>(polygon.first);
      for (int k = 1; k + 1 < polygon.count; ++k)
        pushTriangle(p[0], p[1], p[2 * k], p[2 * k + 1], p[2 * k + 2], p[2 * k + 3], polygon.color);
    }
    for (const auto& line : s.polylines)
      forEachDash(s.points.data() + 2 * static_cast<std::size_t>(line.first), line.count, line.dash_px, line.gap_px,
                  [&](float x0, float y0, float x1, float y1) { pushSegment(x0, y0, x1, y1, line.width, line.color); });
    const auto lines_end = static_cast<GLsizei>(vertices.size());
    instances.clear();
    for (const auto& d : s.discs) instances.push_back({d.cx, d.cy, d.radius, d.color.r, d.color.g, d.color.b, 0});
    const std::size_t disc_count = instances.size();
    for (const auto& m : s.markers) pushMarker(m);
    const auto marker_end = static_cast<GLsizei>(vertices.size());
    upload(triangle_vbo, triangle_capacity, vertices.data(),
           static_cast<GLsizeiptr>(vertices.size() * sizeof(Vertex)));
    upload(disc_vbo, disc_capacity, instances.data(),
           static_cast<GLsizeiptr>(instances.size() * sizeof(DiscInstance)));
    drawTriangles(0, rect_end);

    glUseProgram(heat_program);
    glBindVertexArray(empty_vao);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, heat_texture);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    for (const auto& h : s.heat_maps) {
      if (h.nx <= 0 || h.ny <= 0 || h.cells.size() != static_cast<std::size_t>(h.nx) * h.ny) continue;
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, h.nx, h.ny, 0, GL_RGB, GL_UNSIGNED_BYTE, h.cells.data());
      glUniform4f(heat_rect_loc, static_cast<float>(h.rect.x), static_cast<float>(h.rect.y),
                  static_cast<float>(h.rect.width), static_cast<float>(h.rect.height));
      glDrawArrays(GL_TRIANGLE_STRIP, 0, 4);
    }

    drawTriangles(rect_end, lines_end - rect_end);
    drawDiscs(0, disc_count);
    drawTriangles(lines_end, marker_end - lines_end);
    drawDiscs(disc_count, instances.size() - disc_count);

    glBindFramebuffer(GL_READ_FRAMEBUFFER, msaa_fbo);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, resolve_fbo);
    glBlitFramebuffer(0, 0, width, height, 0, 0, width, height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, resolve_fbo);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, width, height, GL_RGB, GL_UNSIGNED_BYTE, image.rgb.data());
    if (const GLenum err = glGetError(); err != GL_NO_ERROR)
      throw std::runtime_error("Renderer: OpenGL error " + std::to_string(err) + " while drawing");

    // Text is composited on the CPU: baked stb_truetype glyphs, exact and cheap for a few dozen labels.
    const Font& font = Font::shared();
    for (const auto& t : s.texts) font.draw(image, t);
    return image;
  }
};

Renderer::Renderer(int width_px, int height_px, int msaa_samples)
    : impl_(std::make_unique<Impl>(width_px, height_px, msaa_samples)) {}
Renderer::~Renderer() = default;

const Image& Renderer::renderFrame(const Snapshot& snapshot, const Layout& layout) {
  buildScene(snapshot, layout, impl_->width, impl_->height, impl_->scene);
  return impl_->draw(impl_->scene);
}

const Image& Renderer::renderScene(const Scene& scene) { return impl_->draw(scene); }
int Renderer::width() const { return impl_->width; }
int Renderer::height() const { return impl_->height; }

}  // namespace swarm::render
