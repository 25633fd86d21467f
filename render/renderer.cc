// The renderer's GL calls. GL functions come from glvnd's libOpenGL, which dispatches to the
// context current on the thread (EGL or GLX alike).
#include "render/renderer.h"

#define GL_GLEXT_PROTOTYPES 1
#include <GL/gl.h>
#include <GL/glext.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

#include "core/error.h"

namespace binpick::render {
namespace {

const char* kMeshVs = R"(#version 330 core
layout(location = 0) in vec3 p;
layout(location = 1) in vec3 n;
uniform mat4 mvp;
uniform mat3 rot;
out vec3 nw;
void main() { gl_Position = mvp * vec4(p, 1.0); nw = rot * n; }
)";
const char* kMeshFs = R"(#version 330 core
uniform vec4 color;
uniform vec3 light;
uniform vec3 view;
in vec3 nw;
out vec4 o;
void main() {
  vec3 N = normalize(nw);
  float l = 0.30 + 0.45 * abs(dot(N, light)) + 0.25 * abs(dot(N, view));
  o = vec4(color.rgb * l, color.a);
}
)";
const char* kPointVs = R"(#version 330 core
layout(location = 0) in vec3 p;
layout(location = 1) in vec4 c;
uniform mat4 mvp;
uniform float size;
out vec4 vc;
void main() { gl_Position = mvp * vec4(p, 1.0); gl_PointSize = size; vc = c; }
)";
const char* kPointFs = R"(#version 330 core
uniform int round_points;
in vec4 vc;
out vec4 o;
void main() {
  if (round_points == 1) {
    vec2 d = gl_PointCoord - vec2(0.5);
    if (dot(d, d) > 0.25) discard;
  }
  o = vc;
}
)";

GLuint Compile(GLenum type, const char* source, std::string* log) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &source, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char buf[1024];
    glGetShaderInfoLog(s, sizeof buf, nullptr, buf);
    *log += buf;
  }
  return s;
}

GLuint Link(const char* vs, const char* fs, std::string* log) {
  const GLuint v = Compile(GL_VERTEX_SHADER, vs, log);
  const GLuint f = Compile(GL_FRAGMENT_SHADER, fs, log);
  const GLuint p = glCreateProgram();
  glAttachShader(p, v);
  glAttachShader(p, f);
  glLinkProgram(p);
  glDeleteShader(v);
  glDeleteShader(f);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char buf[1024];
    glGetProgramInfoLog(p, sizeof buf, nullptr, buf);
    *log += buf;
  }
  return p;
}

// One interleaved float buffer drawn once.
class Batch {
 public:
  Batch(const std::vector<float>& data, std::initializer_list<int> layout) {
    glGenVertexArrays(1, &vao_);
    glGenBuffers(1, &vbo_);
    glBindVertexArray(vao_);
    glBindBuffer(GL_ARRAY_BUFFER, vbo_);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(data.size() * sizeof(float)), data.data(),
                 GL_STREAM_DRAW);
    const int stride = std::accumulate(layout.begin(), layout.end(), 0);
    int offset = 0, index = 0;
    for (const int n : layout) {
      glEnableVertexAttribArray(static_cast<GLuint>(index));
      glVertexAttribPointer(static_cast<GLuint>(index), n, GL_FLOAT, GL_FALSE,
                            stride * static_cast<GLsizei>(sizeof(float)),
                            reinterpret_cast<const void*>(offset * sizeof(float)));
      offset += n;
      ++index;
    }
    count_ = stride > 0 ? static_cast<GLsizei>(data.size() / static_cast<size_t>(stride)) : 0;
  }
  ~Batch() {
    glDeleteBuffers(1, &vbo_);
    glDeleteVertexArrays(1, &vao_);
  }
  Batch(const Batch&) = delete;
  Batch& operator=(const Batch&) = delete;
  void Draw(GLenum mode) const {
    glBindVertexArray(vao_);
    glDrawArrays(mode, 0, count_);
  }
  void DrawRange(GLenum mode, GLsizei first, GLsizei count) const {
    glBindVertexArray(vao_);
    glDrawArrays(mode, first, std::min(count, count_ - first));
  }
  GLsizei count() const { return count_; }

 private:
  GLuint vao_ = 0, vbo_ = 0;
  GLsizei count_ = 0;
};

Rgba ColorAt(const std::vector<Rgba>& colors, size_t i) {
  if (colors.empty()) return {};
  return colors.size() == 1 ? colors[0] : colors[std::min(i, colors.size() - 1)];
}

void PushColor(std::vector<float>& v, const Rgba& c) { v.insert(v.end(), {c.r, c.g, c.b, c.a}); }

// Flat-shaded triangles: position and face normal per vertex, in the mesh frame.
std::vector<float> MeshTriangles(const core::TriangleMesh& mesh) {
  std::vector<float> v;
  v.reserve(mesh.faces.size() * 18);
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Eigen::Vector3d& a = mesh.vertices[static_cast<size_t>(f[0])];
    const Eigen::Vector3d& b = mesh.vertices[static_cast<size_t>(f[1])];
    const Eigen::Vector3d& c = mesh.vertices[static_cast<size_t>(f[2])];
    Eigen::Vector3d n = (b - a).cross(c - a);
    n = n.norm() > 0 ? n.normalized() : Eigen::Vector3d::UnitZ();
    for (const Eigen::Vector3d* p : {&a, &b, &c}) {
      v.insert(v.end(),
               {static_cast<float>(p->x()), static_cast<float>(p->y()), static_cast<float>(p->z()),
                static_cast<float>(n.x()), static_cast<float>(n.y()), static_cast<float>(n.z())});
    }
  }
  return v;
}

std::vector<float> BoxTriangles(const core::Box& b) {
  core::TriangleMesh m = core::MakeBoxMesh(b.hi - b.lo);
  for (auto& v : m.vertices) v += (b.lo + b.hi) / 2;
  return MeshTriangles(m);
}

// The order i -> (i * step) mod n with step coprime to n near n / golden ratio: a permutation
// of 0..n-1 whose every prefix is spread evenly over the indices (and, for a cloud in scan
// order, over the picture). Deterministic: the same scene draws the same subset.
std::vector<size_t> SpreadOrder(size_t n) {
  std::vector<size_t> order(n);
  if (n == 0) return order;
  size_t step = std::max<size_t>(1, static_cast<size_t>(static_cast<double>(n) * 0.6180339887));
  while (std::gcd(step, n) != 1) ++step;
  for (size_t i = 0; i < n; ++i) order[i] = (i * step) % n;
  return order;
}

std::vector<float> LineVertices(const std::vector<Eigen::Vector3f>& ends,
                                const std::vector<Rgba>& colors) {
  std::vector<float> v;
  v.reserve(ends.size() * 7);
  for (size_t i = 0; i + 1 < ends.size(); i += 2) {
    const Rgba c = ColorAt(colors, i / 2);
    for (size_t k = i; k < i + 2; ++k) {
      v.insert(v.end(), {ends[k].x(), ends[k].y(), ends[k].z()});
      PushColor(v, c);
    }
  }
  return v;
}

}  // namespace

std::vector<std::pair<int, int>> FeatureEdges(const core::TriangleMesh& mesh, double min_angle) {
  std::map<std::pair<int, int>, std::vector<Eigen::Vector3d>> normals;
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Eigen::Vector3d& a = mesh.vertices[static_cast<size_t>(f[0])];
    const Eigen::Vector3d n = (mesh.vertices[static_cast<size_t>(f[1])] - a)
                                  .cross(mesh.vertices[static_cast<size_t>(f[2])] - a);
    for (int k = 0; k < 3; ++k) {
      const int u = f[k], v = f[(k + 1) % 3];
      normals[{std::min(u, v), std::max(u, v)}].push_back(n.norm() > 0 ? n.normalized() : n);
    }
  }
  const double cos_min = std::cos(min_angle);
  std::vector<std::pair<int, int>> edges;
  for (const auto& [edge, ns] : normals) {
    bool feature = ns.size() != 2;  // a boundary or non-manifold edge
    if (!feature) feature = ns[0].dot(ns[1]) < cos_min;
    if (feature) edges.push_back(edge);
  }
  return edges;
}

namespace {

// Every buffer of one scene, built once per scene revision. Meshes and boxes stay in their own
// frames (drawn with their pose); points are stored in a spread order so that any prefix is an
// even subset of the layer (see SpreadOrder).
struct SceneBuffers {
  std::vector<std::unique_ptr<Batch>> points;          // per PointLayer
  std::vector<std::unique_ptr<Batch>> lines;           // per LineLayer
  std::vector<std::unique_ptr<Batch>> mesh_triangles;  // per MeshItem (null without a mesh)
  std::vector<std::unique_ptr<Batch>> mesh_edges;      // per MeshItem (null without edges)
  std::vector<std::unique_ptr<Batch>> box_triangles;   // per BoxItem
  std::vector<std::unique_ptr<Batch>> box_edges;       // per BoxItem
};

std::unique_ptr<SceneBuffers> Upload(const Scene& scene) {
  auto b = std::make_unique<SceneBuffers>();
  const std::initializer_list<int> colored{3, 4};
  for (const PointLayer& layer : scene.points) {
    std::vector<float> v;
    v.reserve(layer.points.size() * 7);
    for (const size_t i : SpreadOrder(layer.points.size())) {
      const Eigen::Vector3f& p = layer.points[i];
      if (!p.allFinite()) continue;
      v.insert(v.end(), {p.x(), p.y(), p.z()});
      PushColor(v, ColorAt(layer.colors, i));
    }
    b->points.push_back(std::make_unique<Batch>(v, colored));
  }
  for (const LineLayer& layer : scene.lines)
    b->lines.push_back(std::make_unique<Batch>(LineVertices(layer.ends, layer.colors), colored));
  for (const MeshItem& item : scene.meshes) {
    b->mesh_triangles.push_back(
        item.mesh
            ? std::make_unique<Batch>(MeshTriangles(*item.mesh), std::initializer_list<int>{3, 3})
            : nullptr);
    if (!item.mesh || !item.edges) {
      b->mesh_edges.push_back(nullptr);
      continue;
    }
    // the outline: the feature edges (not the diagonals of flat faces), darker than the fill
    std::vector<Eigen::Vector3f> ends;
    for (const auto& [u, w] : FeatureEdges(*item.mesh)) {
      ends.push_back((item.X_WM * item.mesh->vertices[static_cast<size_t>(u)]).cast<float>());
      ends.push_back((item.X_WM * item.mesh->vertices[static_cast<size_t>(w)]).cast<float>());
    }
    const Rgba c{item.color.r * 0.6f, item.color.g * 0.6f, item.color.b * 0.6f, 1};
    b->mesh_edges.push_back(std::make_unique<Batch>(LineVertices(ends, {c}), colored));
  }
  for (const BoxItem& box : scene.boxes) {
    b->box_triangles.push_back(
        std::make_unique<Batch>(BoxTriangles(box.box_F), std::initializer_list<int>{3, 3}));
    b->box_edges.push_back(
        std::make_unique<Batch>(LineVertices(BoxEdges(box.box_F, box.X_WF), {box.edge}), colored));
  }
  return b;
}

// A framebuffer drawn into: a colour texture with depth, multisampled through a second
// framebuffer when samples > 1 (resolved into the texture by a blit).
struct Target {
  int samples = 1;
  GLuint fbo = 0, texture = 0, depth = 0;               // single-sample, the texture's
  GLuint msaa_fbo = 0, msaa_color = 0, msaa_depth = 0;  // samples > 1
  int width = 0, height = 0;

  GLuint draw_fbo() const { return samples > 1 ? msaa_fbo : fbo; }

  void Resize(int w, int h) {
    if (w == width && h == height) return;
    Release();
    width = w;
    height = h;
    if (samples > 1) {
      glGenFramebuffers(1, &msaa_fbo);
      glBindFramebuffer(GL_FRAMEBUFFER, msaa_fbo);
      glGenRenderbuffers(1, &msaa_color);
      glBindRenderbuffer(GL_RENDERBUFFER, msaa_color);
      glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_RGBA8, w, h);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, msaa_color);
      glGenRenderbuffers(1, &msaa_depth);
      glBindRenderbuffer(GL_RENDERBUFFER, msaa_depth);
      glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_DEPTH_COMPONENT24, w, h);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, msaa_depth);
      BINPICK_DEMAND(glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE);
    }
    glGenFramebuffers(1, &fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glGenTextures(1, &texture);
    glBindTexture(GL_TEXTURE_2D, texture);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
    // nearest texels: shown 1:1, or magnified while the camera moves, where linear filtering
    // would cost a software rasteriser ~2.5 ms a frame
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, texture, 0);
    if (samples == 1) {
      glGenRenderbuffers(1, &depth);
      glBindRenderbuffer(GL_RENDERBUFFER, depth);
      glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, w, h);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth);
    }
    BINPICK_DEMAND(glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE);
  }

  // resolves the multisampled picture into the texture
  void Resolve() const {
    if (samples == 1) return;
    glBindFramebuffer(GL_READ_FRAMEBUFFER, msaa_fbo);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, fbo);
    glBlitFramebuffer(0, 0, width, height, 0, 0, width, height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  }

  void Release() {
    if (fbo == 0) return;
    if (msaa_fbo != 0) {
      glDeleteFramebuffers(1, &msaa_fbo);
      glDeleteRenderbuffers(1, &msaa_color);
      glDeleteRenderbuffers(1, &msaa_depth);
    }
    glDeleteFramebuffers(1, &fbo);
    glDeleteTextures(1, &texture);
    if (depth != 0) glDeleteRenderbuffers(1, &depth);
    fbo = texture = depth = msaa_fbo = msaa_color = msaa_depth = 0;
    width = height = 0;
  }
};

// What one call draws of a picture, in the picture's order: its start (clear, opaque meshes), a
// range of each point layer's buffer, the lines and outlines, a range of the translucent items
// far to near, its end (box outlines, resolve). Draw runs all of it; DrawInSteps a piece a call.
struct Pass {
  bool begin = true;                                       // clear, opaque meshes
  std::vector<std::pair<GLsizei, GLsizei>> points;         // per layer: first, count
  bool lines = true;                                       // lines, mesh outlines
  size_t translucent_from = 0, translucent_to = SIZE_MAX;  // of the far-to-near order
  bool end = true;                                         // box outlines, resolve
};

}  // namespace

struct Renderer::Impl {
  uint64_t cached_revision = 0;
  std::unique_ptr<SceneBuffers> buffers;
  GLuint mesh_program = 0, point_program = 0;
  Target antialiased;  // DrawOptions::antialias, and DrawInSteps
  Target plain;        // one sample per pixel
  const Target* last = nullptr;
  // a picture DrawInSteps is drawing into `antialiased`
  struct Progress {
    uint64_t revision = 0;
    OrbitCamera camera;
    int width = 0, height = 0;
    int stage = 0;     // next: 0 start, 1 points, 2 lines, 3 translucent items, 4 end
    size_t drawn = 0;  // points drawn so far, over all layers in order
    size_t translucent_drawn = 0;
    bool done = false;
  };
  std::optional<Progress> progressive;

  void EnsureBuffers(const Scene& scene);
  void Run(const Scene& scene, const OrbitCamera& camera, Target& target, const Pass& pass);
};

core::Result<std::unique_ptr<Renderer>> Renderer::Create(int msaa_samples) {
  using R = core::Result<std::unique_ptr<Renderer>>;
  BINPICK_THROW_UNLESS(
      msaa_samples == 1 || msaa_samples == 2 || msaa_samples == 4 || msaa_samples == 8,
      "msaa samples must be 1, 2, 4 or 8, got " << msaa_samples);
  const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  if (version == nullptr) return R::Error("no current OpenGL context");
  GLint major = 0, minor = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &major);
  glGetIntegerv(GL_MINOR_VERSION, &minor);
  if (major * 10 + minor < 33)
    return R::Error(std::string("OpenGL 3.3 core needed, the context is ") + version);
  auto impl = std::make_unique<Impl>();
  impl->antialiased.samples = msaa_samples;
  std::string log;
  impl->mesh_program = Link(kMeshVs, kMeshFs, &log);
  impl->point_program = Link(kPointVs, kPointFs, &log);
  if (!log.empty()) return R::Error("shader compilation failed: " + log);
  return R::Ok(std::unique_ptr<Renderer>(new Renderer(std::move(impl))));
}

Renderer::Renderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Renderer::~Renderer() {
  impl_->buffers.reset();
  impl_->antialiased.Release();
  impl_->plain.Release();
  glDeleteProgram(impl_->mesh_program);
  glDeleteProgram(impl_->point_program);
}

void Renderer::Impl::Run(const Scene& scene, const OrbitCamera& camera, Target& target,
                         const Pass& pass) {
  const SceneBuffers& buf = *buffers;
  const int width = target.width, height = target.height;
  glBindFramebuffer(GL_FRAMEBUFFER, target.draw_fbo());
  glViewport(0, 0, width, height);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LEQUAL);
  glDisable(GL_CULL_FACE);
  glDisable(GL_SCISSOR_TEST);
  glEnable(GL_PROGRAM_POINT_SIZE);
  glEnable(GL_BLEND);
  glBlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  glDepthMask(GL_TRUE);
  if (pass.begin) {
    glClearColor(scene.background.r, scene.background.g, scene.background.b, scene.background.a);
    glClearDepth(1.0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  }

  const Eigen::Matrix4f vp = camera.Projection(static_cast<double>(width) / height) * camera.View();
  const Eigen::Matrix3d axes = camera.Axes();
  const Eigen::Vector3f view_dir = (-axes.col(2)).cast<float>();
  // a light from above the camera's left shoulder
  const Eigen::Vector3f light =
      (-axes.col(2) + 0.6 * axes.col(1) - 0.4 * axes.col(0)).normalized().cast<float>();

  auto draw_mesh = [&](const Batch& triangles, const core::Pose& X_WM, const Rgba& color) {
    glUseProgram(mesh_program);
    const Eigen::Matrix4f mvp = vp * X_WM.matrix().cast<float>();
    const Eigen::Matrix3f rot = X_WM.linear().cast<float>();
    glUniformMatrix4fv(glGetUniformLocation(mesh_program, "mvp"), 1, GL_FALSE, mvp.data());
    glUniformMatrix3fv(glGetUniformLocation(mesh_program, "rot"), 1, GL_FALSE, rot.data());
    glUniform4f(glGetUniformLocation(mesh_program, "color"), color.r, color.g, color.b, color.a);
    glUniform3fv(glGetUniformLocation(mesh_program, "light"), 1, light.data());
    glUniform3fv(glGetUniformLocation(mesh_program, "view"), 1, view_dir.data());
    triangles.Draw(GL_TRIANGLES);
  };
  auto use_points = [&](float size, bool round) {
    glUseProgram(point_program);
    glUniformMatrix4fv(glGetUniformLocation(point_program, "mvp"), 1, GL_FALSE, vp.data());
    glUniform1f(glGetUniformLocation(point_program, "size"), size);
    glUniform1i(glGetUniformLocation(point_program, "round_points"), round ? 1 : 0);
  };
  auto draw_lines = [&](const Batch& lines, float width_px) {
    use_points(1, false);
    glLineWidth(width_px);
    lines.Draw(GL_LINES);
  };

  if (pass.begin) {
    for (size_t k = 0; k < scene.meshes.size(); ++k)  // opaque meshes
      if (buf.mesh_triangles[k] && scene.meshes[k].color.a >= 1)
        draw_mesh(*buf.mesh_triangles[k], scene.meshes[k].X_WM, scene.meshes[k].color);
  }
  for (size_t k = 0; k < scene.points.size() && k < pass.points.size(); ++k) {
    const auto [first, count] = pass.points[k];
    if (count <= 0) continue;
    use_points(scene.points[k].size_px, true);
    buf.points[k]->DrawRange(GL_POINTS, first, count);
  }
  if (pass.lines) {
    for (size_t k = 0; k < scene.lines.size(); ++k)
      draw_lines(*buf.lines[k], scene.lines[k].width_px);
    for (const auto& edges : buf.mesh_edges)
      if (edges) draw_lines(*edges, 1);
  }
  // translucent meshes and boxes, far to near, not writing depth
  struct Translucent {
    double depth;
    size_t mesh = SIZE_MAX, box = SIZE_MAX;
  };
  std::vector<Translucent> translucent;
  const Eigen::Vector3d eye = camera.Eye();
  for (size_t k = 0; k < scene.meshes.size(); ++k)
    if (scene.meshes[k].mesh && scene.meshes[k].color.a < 1)
      translucent.push_back({(scene.meshes[k].X_WM.translation() - eye).norm(), k, SIZE_MAX});
  for (size_t k = 0; k < scene.boxes.size(); ++k) {
    const BoxItem& box = scene.boxes[k];
    translucent.push_back(
        {(box.X_WF * ((box.box_F.lo + box.box_F.hi) / 2) - eye).norm(), SIZE_MAX, k});
  }
  std::stable_sort(translucent.begin(), translucent.end(),
                   [](const Translucent& a, const Translucent& b) { return a.depth > b.depth; });
  glDepthMask(GL_FALSE);
  for (size_t i = pass.translucent_from; i < std::min(pass.translucent_to, translucent.size());
       ++i) {
    const Translucent& t = translucent[i];
    if (t.mesh != SIZE_MAX)
      draw_mesh(*buf.mesh_triangles[t.mesh], scene.meshes[t.mesh].X_WM, scene.meshes[t.mesh].color);
    else
      draw_mesh(*buf.box_triangles[t.box], scene.boxes[t.box].X_WF, scene.boxes[t.box].fill);
  }
  glDepthMask(GL_TRUE);
  if (pass.end)
    for (const auto& edges : buf.box_edges) draw_lines(*edges, 1);
  glBindVertexArray(0);
  glUseProgram(0);
  if (pass.end) target.Resolve();
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

void Renderer::Impl::EnsureBuffers(const Scene& scene) {
  // kept while the revision stays (a scene changed under the same revision breaks the
  // contract; the counts catch the commonest case, items added or removed)
  const bool same_counts = buffers && buffers->points.size() == scene.points.size() &&
                           buffers->lines.size() == scene.lines.size() &&
                           buffers->mesh_triangles.size() == scene.meshes.size() &&
                           buffers->box_triangles.size() == scene.boxes.size();
  if (same_counts && scene.revision != 0 && scene.revision == cached_revision) return;
  buffers.reset();
  buffers = Upload(scene);
  cached_revision = scene.revision;
  progressive.reset();  // its buffers are gone
}

unsigned Renderer::Draw(const Scene& scene, const OrbitCamera& camera, int width, int height,
                        const DrawOptions& options) {
  BINPICK_THROW_UNLESS(width >= 1 && height >= 1 && width <= 8192 && height <= 8192,
                       "render size must be within 1..8192, got " << width << "x" << height);
  BINPICK_THROW_UNLESS(options.point_budget >= 0,
                       "point budget must be >= 0, got " << options.point_budget);
  Impl& m = *impl_;
  Target& target = options.antialias ? m.antialiased : m.plain;
  if (options.antialias) m.progressive.reset();  // its target is drawn over
  target.Resize(width, height);
  m.last = &target;
  m.EnsureBuffers(scene);
  // points: all of them, or each layer's share of the budget (an even subset, its prefix)
  size_t total = 0;
  for (const auto& batch : m.buffers->points) total += static_cast<size_t>(batch->count());
  Pass pass;
  for (const auto& batch : m.buffers->points) {
    GLsizei count = batch->count();
    if (options.point_budget > 0 && total > static_cast<size_t>(options.point_budget))
      count = static_cast<GLsizei>(static_cast<double>(batch->count()) * options.point_budget /
                                   static_cast<double>(total));
    pass.points.emplace_back(0, count);
  }
  m.Run(scene, camera, target, pass);
  return target.texture;
}

std::optional<unsigned> Renderer::DrawInSteps(const Scene& scene, const OrbitCamera& camera,
                                              int width, int height, int points_per_step) {
  BINPICK_THROW_UNLESS(width >= 1 && height >= 1 && width <= 8192 && height <= 8192,
                       "render size must be within 1..8192, got " << width << "x" << height);
  BINPICK_THROW_UNLESS(points_per_step >= 1,
                       "points per step must be >= 1, got " << points_per_step);
  BINPICK_THROW_UNLESS(scene.revision != 0,
                       "a scene drawn in steps needs a revision (NewSceneRevision)");
  Impl& m = *impl_;
  m.EnsureBuffers(scene);
  auto& p = m.progressive;
  if (p && (p->revision != scene.revision || p->width != width || p->height != height ||
            !(p->camera == camera)))
    p.reset();
  Target& target = m.antialiased;
  if (!p) {
    target.Resize(width, height);
    p = Impl::Progress{scene.revision, camera, width, height};
  } else if (p->done) {
    m.last = &target;
    return target.texture;
  }
  m.last = &target;
  // one bounded piece of the picture a call, in the picture's order
  Pass pass;
  pass.begin = pass.lines = pass.end = false;
  pass.translucent_from = pass.translucent_to = 0;
  size_t total = 0;
  for (const auto& batch : m.buffers->points) total += static_cast<size_t>(batch->count());
  if (p->stage == 1 && p->drawn >= total) p->stage = 2;
  switch (p->stage) {
    case 0:
      pass.begin = true;
      p->stage = 1;
      break;
    case 1: {
      size_t budget = static_cast<size_t>(points_per_step), offset = 0;
      for (const auto& batch : m.buffers->points) {
        const size_t n = static_cast<size_t>(batch->count());
        // this layer's part of the next stretch of the prefix over all layers
        const size_t from = std::clamp(p->drawn, offset, offset + n) - offset;
        const size_t count = std::min(n - from, budget);
        pass.points.emplace_back(static_cast<GLsizei>(from), static_cast<GLsizei>(count));
        budget -= count;
        p->drawn += count;
        offset += n;
      }
      break;
    }
    case 2:
      pass.lines = true;
      p->stage = 3;
      break;
    case 3: {
      // translucent fills cost a software rasteriser most (big, multisampled): a few a call
      constexpr size_t kTranslucentPerStep = 3;
      size_t items = scene.boxes.size();
      for (const MeshItem& item : scene.meshes) items += item.mesh && item.color.a < 1 ? 1 : 0;
      pass.translucent_from = p->translucent_drawn;
      pass.translucent_to = std::min(items, p->translucent_drawn + kTranslucentPerStep);
      p->translucent_drawn = pass.translucent_to;
      if (p->translucent_drawn >= items) p->stage = 4;
      break;
    }
    default:
      pass.end = true;
      break;
  }
  m.Run(scene, camera, target, pass);
  if (!pass.end) return std::nullopt;
  p->done = true;
  return target.texture;
}

Image Renderer::Render(const Scene& scene, const OrbitCamera& camera, int width, int height,
                       const DrawOptions& options) {
  Draw(scene, camera, width, height, options);
  return ReadBack();
}

Image Renderer::ReadBack() const {
  if (impl_->last == nullptr) return {};
  GLint previous = 0;
  glGetIntegerv(GL_FRAMEBUFFER_BINDING, &previous);
  glBindFramebuffer(GL_FRAMEBUFFER, impl_->last->fbo);
  Image im = ReadFramebuffer(impl_->last->width, impl_->last->height);
  glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(previous));
  return im;
}

Image ReadFramebuffer(int width, int height) {
  Image im;
  im.width = width;
  im.height = height;
  im.rgba.resize(static_cast<size_t>(width) * height * 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, im.rgba.data());
  // GL's rows run bottom up
  const size_t row = static_cast<size_t>(width) * 4;
  std::vector<uint8_t> tmp(row);
  for (int y = 0; y < height / 2; ++y) {
    uint8_t* a = im.rgba.data() + static_cast<size_t>(y) * row;
    uint8_t* b = im.rgba.data() + static_cast<size_t>(height - 1 - y) * row;
    std::memcpy(tmp.data(), a, row);
    std::memcpy(a, b, row);
    std::memcpy(b, tmp.data(), row);
  }
  return im;
}

}  // namespace binpick::render
