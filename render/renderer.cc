// The renderer's GL calls. GL functions come from glvnd's libOpenGL, which dispatches to the
// context current on the thread (EGL or GLX alike).
#include "render/renderer.h"

#define GL_GLEXT_PROTOTYPES 1
#include <GL/gl.h>
#include <GL/glext.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <numeric>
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
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(data.size() * sizeof(float)),
                 data.data(), GL_STREAM_DRAW);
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

 private:
  GLuint vao_ = 0, vbo_ = 0;
  GLsizei count_ = 0;
};

Rgba ColorAt(const std::vector<Rgba>& colors, size_t i) {
  if (colors.empty()) return {};
  return colors.size() == 1 ? colors[0] : colors[std::min(i, colors.size() - 1)];
}

void PushColor(std::vector<float>& v, const Rgba& c) {
  v.insert(v.end(), {c.r, c.g, c.b, c.a});
}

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
      v.insert(v.end(), {static_cast<float>(p->x()), static_cast<float>(p->y()),
                         static_cast<float>(p->z()), static_cast<float>(n.x()),
                         static_cast<float>(n.y()), static_cast<float>(n.z())});
    }
  }
  return v;
}

std::vector<float> BoxTriangles(const core::Box& b) {
  core::TriangleMesh m = core::MakeBoxMesh(b.hi - b.lo);
  for (auto& v : m.vertices) v += (b.lo + b.hi) / 2;
  return MeshTriangles(m);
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

struct Renderer::Impl {
  int samples = 4;
  uint64_t cached_revision = 0;
  std::vector<std::unique_ptr<Batch>> cached_points;
  GLuint mesh_program = 0, point_program = 0;
  GLuint msaa_fbo = 0, msaa_color = 0, msaa_depth = 0;
  GLuint resolve_fbo = 0, resolve_texture = 0;
  int width = 0, height = 0;

  void Resize(int w, int h) {
    if (w == width && h == height) return;
    Release();
    width = w;
    height = h;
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
    glGenFramebuffers(1, &resolve_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, resolve_fbo);
    glGenTextures(1, &resolve_texture);
    glBindTexture(GL_TEXTURE_2D, resolve_texture);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, resolve_texture,
                           0);
    BINPICK_DEMAND(glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE);
  }

  void Release() {
    if (msaa_fbo == 0) return;
    glDeleteFramebuffers(1, &msaa_fbo);
    glDeleteRenderbuffers(1, &msaa_color);
    glDeleteRenderbuffers(1, &msaa_depth);
    glDeleteFramebuffers(1, &resolve_fbo);
    glDeleteTextures(1, &resolve_texture);
    msaa_fbo = msaa_color = msaa_depth = resolve_fbo = resolve_texture = 0;
    width = height = 0;
  }
};

core::Result<std::unique_ptr<Renderer>> Renderer::Create(int msaa_samples) {
  using R = core::Result<std::unique_ptr<Renderer>>;
  BINPICK_THROW_UNLESS(msaa_samples == 1 || msaa_samples == 2 || msaa_samples == 4 ||
                           msaa_samples == 8,
                       "msaa samples must be 1, 2, 4 or 8, got " << msaa_samples);
  const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  if (version == nullptr) return R::Error("no current OpenGL context");
  GLint major = 0, minor = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &major);
  glGetIntegerv(GL_MINOR_VERSION, &minor);
  if (major * 10 + minor < 33)
    return R::Error(std::string("OpenGL 3.3 core needed, the context is ") + version);
  auto impl = std::make_unique<Impl>();
  impl->samples = msaa_samples;
  std::string log;
  impl->mesh_program = Link(kMeshVs, kMeshFs, &log);
  impl->point_program = Link(kPointVs, kPointFs, &log);
  if (!log.empty()) return R::Error("shader compilation failed: " + log);
  return R::Ok(std::unique_ptr<Renderer>(new Renderer(std::move(impl))));
}

Renderer::Renderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Renderer::~Renderer() {
  impl_->cached_points.clear();
  impl_->Release();
  glDeleteProgram(impl_->mesh_program);
  glDeleteProgram(impl_->point_program);
}

unsigned Renderer::Draw(const Scene& scene, const OrbitCamera& camera, int width, int height) {
  BINPICK_THROW_UNLESS(width >= 1 && height >= 1 && width <= 8192 && height <= 8192,
                       "render size must be within 1..8192, got " << width << "x" << height);
  Impl& m = *impl_;
  m.Resize(width, height);
  glBindFramebuffer(GL_FRAMEBUFFER, m.msaa_fbo);
  glViewport(0, 0, width, height);
  glClearColor(scene.background.r, scene.background.g, scene.background.b, scene.background.a);
  glClearDepth(1.0);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LEQUAL);
  glDisable(GL_CULL_FACE);
  glDisable(GL_SCISSOR_TEST);
  glEnable(GL_PROGRAM_POINT_SIZE);
  glEnable(GL_BLEND);
  glBlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  glDepthMask(GL_TRUE);

  const Eigen::Matrix4f vp = camera.Projection(static_cast<double>(width) / height) * camera.View();
  const Eigen::Matrix3d axes = camera.Axes();
  const Eigen::Vector3f view_dir = (-axes.col(2)).cast<float>();
  // a light from above the camera's left shoulder
  const Eigen::Vector3f light =
      (-axes.col(2) + 0.6 * axes.col(1) - 0.4 * axes.col(0)).normalized().cast<float>();

  auto draw_mesh = [&](const std::vector<float>& triangles, const core::Pose& X_WM,
                       const Rgba& color) {
    glUseProgram(m.mesh_program);
    const Eigen::Matrix4f mvp = vp * X_WM.matrix().cast<float>();
    const Eigen::Matrix3f rot = X_WM.linear().cast<float>();
    glUniformMatrix4fv(glGetUniformLocation(m.mesh_program, "mvp"), 1, GL_FALSE, mvp.data());
    glUniformMatrix3fv(glGetUniformLocation(m.mesh_program, "rot"), 1, GL_FALSE, rot.data());
    glUniform4f(glGetUniformLocation(m.mesh_program, "color"), color.r, color.g, color.b,
                color.a);
    glUniform3fv(glGetUniformLocation(m.mesh_program, "light"), 1, light.data());
    glUniform3fv(glGetUniformLocation(m.mesh_program, "view"), 1, view_dir.data());
    Batch(triangles, {3, 3}).Draw(GL_TRIANGLES);
  };
  auto use_points = [&](float size, bool round) {
    glUseProgram(m.point_program);
    glUniformMatrix4fv(glGetUniformLocation(m.point_program, "mvp"), 1, GL_FALSE, vp.data());
    glUniform1f(glGetUniformLocation(m.point_program, "size"), size);
    glUniform1i(glGetUniformLocation(m.point_program, "round_points"), round ? 1 : 0);
  };
  auto draw_lines = [&](const std::vector<Eigen::Vector3f>& ends, const std::vector<Rgba>& colors,
                        float width_px) {
    std::vector<float> v;
    v.reserve(ends.size() * 7);
    for (size_t i = 0; i + 1 < ends.size(); i += 2) {
      const Rgba c = ColorAt(colors, i / 2);
      for (size_t k = i; k < i + 2; ++k) {
        v.insert(v.end(), {ends[k].x(), ends[k].y(), ends[k].z()});
        PushColor(v, c);
      }
    }
    use_points(1, false);
    glLineWidth(width_px);
    Batch(v, {3, 4}).Draw(GL_LINES);
  };

  // opaque meshes
  for (const MeshItem& item : scene.meshes)
    if (item.mesh && item.color.a >= 1) draw_mesh(MeshTriangles(*item.mesh), item.X_WM, item.color);
  // points: kept on the GPU while the scene's revision stays
  if (scene.revision == 0 || scene.revision != m.cached_revision) {
    m.cached_points.clear();
    for (const PointLayer& layer : scene.points) {
      std::vector<float> v;
      v.reserve(layer.points.size() * 7);
      for (size_t i = 0; i < layer.points.size(); ++i) {
        const Eigen::Vector3f& p = layer.points[i];
        if (!p.allFinite()) continue;
        v.insert(v.end(), {p.x(), p.y(), p.z()});
        PushColor(v, ColorAt(layer.colors, i));
      }
      m.cached_points.push_back(std::make_unique<Batch>(v, std::initializer_list<int>{3, 4}));
    }
    m.cached_revision = scene.revision;
  }
  for (size_t k = 0; k < scene.points.size() && k < m.cached_points.size(); ++k) {
    use_points(scene.points[k].size_px, true);
    m.cached_points[k]->Draw(GL_POINTS);
  }
  for (const LineLayer& layer : scene.lines) draw_lines(layer.ends, layer.colors, layer.width_px);
  // mesh outlines: the feature edges (not the diagonals of flat faces)
  for (const MeshItem& item : scene.meshes) {
    if (!item.mesh || !item.edges) continue;
    std::vector<Eigen::Vector3f> ends;
    for (const auto& [a, b] : FeatureEdges(*item.mesh)) {
      ends.push_back((item.X_WM * item.mesh->vertices[static_cast<size_t>(a)]).cast<float>());
      ends.push_back((item.X_WM * item.mesh->vertices[static_cast<size_t>(b)]).cast<float>());
    }
    Rgba c = item.color;
    c.r *= 0.6f;
    c.g *= 0.6f;
    c.b *= 0.6f;
    c.a = 1;
    draw_lines(ends, {c}, 1);
  }
  // translucent meshes and boxes, far to near, not writing depth
  struct Translucent {
    double depth;
    const MeshItem* mesh;
    const BoxItem* box;
  };
  std::vector<Translucent> translucent;
  const Eigen::Vector3d eye = camera.Eye();
  for (const MeshItem& item : scene.meshes)
    if (item.mesh && item.color.a < 1)
      translucent.push_back({(item.X_WM.translation() - eye).norm(), &item, nullptr});
  for (const BoxItem& box : scene.boxes)
    translucent.push_back(
        {(box.X_WF * ((box.box_F.lo + box.box_F.hi) / 2) - eye).norm(), nullptr, &box});
  std::stable_sort(translucent.begin(), translucent.end(),
                   [](const Translucent& a, const Translucent& b) { return a.depth > b.depth; });
  glDepthMask(GL_FALSE);
  for (const Translucent& t : translucent) {
    if (t.mesh != nullptr) draw_mesh(MeshTriangles(*t.mesh->mesh), t.mesh->X_WM, t.mesh->color);
    else draw_mesh(BoxTriangles(t.box->box_F), t.box->X_WF, t.box->fill);
  }
  glDepthMask(GL_TRUE);
  for (const BoxItem& box : scene.boxes) draw_lines(BoxEdges(box.box_F, box.X_WF), {box.edge}, 1);

  glBindVertexArray(0);
  glUseProgram(0);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, m.msaa_fbo);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, m.resolve_fbo);
  glBlitFramebuffer(0, 0, width, height, 0, 0, width, height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  return m.resolve_texture;
}

Image Renderer::Render(const Scene& scene, const OrbitCamera& camera, int width, int height) {
  Draw(scene, camera, width, height);
  return ReadBack();
}

Image Renderer::ReadBack() const {
  if (impl_->resolve_fbo == 0) return {};
  GLint previous = 0;
  glGetIntegerv(GL_FRAMEBUFFER_BINDING, &previous);
  glBindFramebuffer(GL_FRAMEBUFFER, impl_->resolve_fbo);
  Image im = ReadFramebuffer(impl_->width, impl_->height);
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
