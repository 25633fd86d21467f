#include "app/report/foxglove.h"

#include <cctype>
#include <cstring>
#include <stdexcept>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

namespace binpick::app::foxglove {
namespace {

using nlohmann::ordered_json;

// --- the JSON Schemas, built from the fields of Foxglove's message definitions ------------

ordered_json Object(const std::string& title, ordered_json properties) {
  return {{"title", title}, {"type", "object"}, {"properties", std::move(properties)}};
}
ordered_json Type(const char* type) { return {{"type", type}}; }
ordered_json ArrayOf(ordered_json items) {
  return {{"type", "array"}, {"items", std::move(items)}};
}
ordered_json Bytes() { return {{"type", "string"}, {"contentEncoding", "base64"}}; }
ordered_json Enum(const std::string& title, std::initializer_list<const char*> names) {
  ordered_json one_of = ordered_json::array();
  int i = 0;
  for (const char* n : names) one_of.push_back({{"title", n}, {"const", i++}});
  return {{"title", title}, {"oneOf", one_of}};
}
ordered_json Time(const char* title = "time") {
  return {{"type", "object"},
          {"title", title},
          {"properties",
           {{"sec", {{"type", "integer"}}},
            {"nsec", {{"type", "integer"}, {"minimum", 0}, {"maximum", 999999999}}}}}};
}
ordered_json Vector3() {
  return Object("foxglove.Vector3",
                {{"x", Type("number")}, {"y", Type("number")}, {"z", Type("number")}});
}
ordered_json Point3() {
  return Object("foxglove.Point3",
                {{"x", Type("number")}, {"y", Type("number")}, {"z", Type("number")}});
}
ordered_json Quaternion() {
  return Object(
      "foxglove.Quaternion",
      {{"x", Type("number")}, {"y", Type("number")}, {"z", Type("number")}, {"w", Type("number")}});
}
ordered_json PoseSchema() {
  return Object("foxglove.Pose", {{"position", Vector3()}, {"orientation", Quaternion()}});
}
ordered_json Color() {
  return Object(
      "foxglove.Color",
      {{"r", Type("number")}, {"g", Type("number")}, {"b", Type("number")}, {"a", Type("number")}});
}

ordered_json SceneUpdateSchema() {
  const ordered_json deletion =
      Object("foxglove.SceneEntityDeletion",
             {{"timestamp", Time()},
              {"type", Enum("foxglove.SceneEntityDeletionType", {"MATCHING_ID", "ALL"})},
              {"id", Type("string")}});
  const ordered_json cube = Object(
      "foxglove.CubePrimitive", {{"pose", PoseSchema()}, {"size", Vector3()}, {"color", Color()}});
  const ordered_json line =
      Object("foxglove.LinePrimitive",
             {{"type", Enum("foxglove.LineType", {"LINE_STRIP", "LINE_LOOP", "LINE_LIST"})},
              {"pose", PoseSchema()},
              {"thickness", Type("number")},
              {"scale_invariant", Type("boolean")},
              {"points", ArrayOf(Point3())},
              {"color", Color()},
              {"colors", ArrayOf(Color())},
              {"indices", ArrayOf({{"type", "integer"}, {"minimum", 0}})}});
  const ordered_json triangles =
      Object("foxglove.TriangleListPrimitive",
             {{"pose", PoseSchema()},
              {"points", ArrayOf(Point3())},
              {"color", Color()},
              {"colors", ArrayOf(Color())},
              {"indices", ArrayOf({{"type", "integer"}, {"minimum", 0}})}});
  const ordered_json key_value =
      Object("foxglove.KeyValuePair", {{"key", Type("string")}, {"value", Type("string")}});
  const ordered_json entity =
      Object("foxglove.SceneEntity", {{"timestamp", Time()},
                                      {"frame_id", Type("string")},
                                      {"id", Type("string")},
                                      {"lifetime", Time("duration")},
                                      {"frame_locked", Type("boolean")},
                                      {"metadata", ArrayOf(key_value)},
                                      {"arrows", ArrayOf(Type("object"))},
                                      {"cubes", ArrayOf(cube)},
                                      {"spheres", ArrayOf(Type("object"))},
                                      {"cylinders", ArrayOf(Type("object"))},
                                      {"lines", ArrayOf(line)},
                                      {"triangles", ArrayOf(triangles)},
                                      {"texts", ArrayOf(Type("object"))},
                                      {"models", ArrayOf(Type("object"))}});
  return Object("foxglove.SceneUpdate",
                {{"deletions", ArrayOf(deletion)}, {"entities", ArrayOf(entity)}});
}

ordered_json PointCloudSchema() {
  const ordered_json field =
      Object("foxglove.PackedElementField",
             {{"name", Type("string")},
              {"offset", {{"type", "integer"}, {"minimum", 0}}},
              {"type", Enum("foxglove.NumericType", {"UNKNOWN", "UINT8", "INT8", "UINT16", "INT16",
                                                     "UINT32", "INT32", "FLOAT32", "FLOAT64"})}});
  return Object("foxglove.PointCloud", {{"timestamp", Time()},
                                        {"frame_id", Type("string")},
                                        {"pose", PoseSchema()},
                                        {"point_stride", {{"type", "integer"}, {"minimum", 0}}},
                                        {"fields", ArrayOf(field)},
                                        {"data", Bytes()}});
}

ordered_json RawImageSchema() {
  return Object("foxglove.RawImage", {{"timestamp", Time()},
                                      {"frame_id", Type("string")},
                                      {"width", {{"type", "integer"}, {"minimum", 0}}},
                                      {"height", {{"type", "integer"}, {"minimum", 0}}},
                                      {"encoding", Type("string")},
                                      {"step", {{"type", "integer"}, {"minimum", 0}}},
                                      {"data", Bytes()}});
}

ordered_json CameraCalibrationSchema() {
  auto numbers = [](int n) {
    return ordered_json{
        {"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", n}, {"maxItems", n}};
  };
  return Object("foxglove.CameraCalibration", {{"timestamp", Time()},
                                               {"frame_id", Type("string")},
                                               {"width", {{"type", "integer"}, {"minimum", 0}}},
                                               {"height", {{"type", "integer"}, {"minimum", 0}}},
                                               {"distortion_model", Type("string")},
                                               {"D", ArrayOf(Type("number"))},
                                               {"K", numbers(9)},
                                               {"R", numbers(9)},
                                               {"P", numbers(12)}});
}

ordered_json FrameTransformsSchema() {
  const ordered_json transform =
      Object("foxglove.FrameTransform", {{"timestamp", Time()},
                                         {"parent_frame_id", Type("string")},
                                         {"child_frame_id", Type("string")},
                                         {"translation", Vector3()},
                                         {"rotation", Quaternion()}});
  return Object("foxglove.FrameTransforms", {{"transforms", ArrayOf(transform)}});
}

// --- messages -----------------------------------------------------------------------------

ordered_json Stamp(uint64_t t_ns) {
  return {{"sec", t_ns / 1000000000ull}, {"nsec", t_ns % 1000000000ull}};
}
ordered_json PoseJson(const core::Pose& X) {
  const Eigen::Quaterniond q(X.linear());
  const Eigen::Vector3d p = X.translation();
  return {{"position", {{"x", p.x()}, {"y", p.y()}, {"z", p.z()}}},
          {"orientation", {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}}}};
}
ordered_json ColorJson(const render::Rgba& c) {
  return {{"r", c.r}, {"g", c.g}, {"b", c.b}, {"a", c.a}};
}
template <typename V>
ordered_json PointJson(const V& p) {
  return {{"x", static_cast<double>(p.x())},
          {"y", static_cast<double>(p.y())},
          {"z", static_cast<double>(p.z())}};
}

std::string Base64(std::string_view bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = (uint32_t(uint8_t(bytes[i])) << 16) |
                       (uint32_t(uint8_t(bytes[i + 1])) << 8) | uint32_t(uint8_t(bytes[i + 2]));
    out += {kAlphabet[v >> 18], kAlphabet[(v >> 12) & 63], kAlphabet[(v >> 6) & 63],
            kAlphabet[v & 63]};
  }
  if (i + 1 == bytes.size()) {
    const uint32_t v = uint32_t(uint8_t(bytes[i])) << 16;
    out += {kAlphabet[v >> 18], kAlphabet[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == bytes.size()) {
    const uint32_t v = (uint32_t(uint8_t(bytes[i])) << 16) | (uint32_t(uint8_t(bytes[i + 1])) << 8);
    out += {kAlphabet[v >> 18], kAlphabet[(v >> 12) & 63], kAlphabet[(v >> 6) & 63], '='};
  }
  return out;
}

uint8_t Channel(float v) {
  return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255));
}

ordered_json Entity(uint64_t t_ns, const std::string& frame, const std::string& id) {
  return {{"timestamp", Stamp(t_ns)},
          {"frame_id", frame},
          {"id", id},
          {"lifetime", {{"sec", 0}, {"nsec", 0}}},
          {"frame_locked", false},
          {"metadata", ordered_json::array()},
          {"arrows", ordered_json::array()},
          {"cubes", ordered_json::array()},
          {"spheres", ordered_json::array()},
          {"cylinders", ordered_json::array()},
          {"lines", ordered_json::array()},
          {"triangles", ordered_json::array()},
          {"texts", ordered_json::array()},
          {"models", ordered_json::array()}};
}

ordered_json LineList(const std::vector<Eigen::Vector3f>& ends,
                      const std::vector<render::Rgba>& colors, float width_px) {
  ordered_json l = {{"type", 2},
                    {"pose", PoseJson(core::Pose::Identity())},
                    {"thickness", width_px},
                    {"scale_invariant", true},
                    {"points", ordered_json::array()},
                    {"color", ColorJson(colors.empty() ? render::Rgba{} : colors.front())},
                    {"colors", ordered_json::array()},
                    {"indices", ordered_json::array()}};
  for (const auto& p : ends) l["points"].push_back(PointJson(p));
  if (colors.size() > 1) {  // one a segment: both its ends
    for (size_t i = 0; i < ends.size(); ++i)
      l["colors"].push_back(ColorJson(colors[std::min(i / 2, colors.size() - 1)]));
  }
  return l;
}

}  // namespace

std::string JsonSchema(std::string_view name) {
  ordered_json s;
  if (name == "foxglove.SceneUpdate")
    s = SceneUpdateSchema();
  else if (name == "foxglove.PointCloud")
    s = PointCloudSchema();
  else if (name == "foxglove.RawImage")
    s = RawImageSchema();
  else if (name == "foxglove.CameraCalibration")
    s = CameraCalibrationSchema();
  else if (name == "foxglove.FrameTransforms")
    s = FrameTransformsSchema();
  else
    throw std::invalid_argument("no JSON Schema for '" + std::string(name) + "'");
  return s.dump();
}

std::string PointCloudJson(uint64_t t_ns, const std::string& frame,
                           const render::PointLayer& layer) {
  constexpr size_t kStride = 16;
  std::string data(layer.points.size() * kStride, '\0');
  for (size_t i = 0; i < layer.points.size(); ++i) {
    char* at = data.data() + i * kStride;
    const Eigen::Vector3f& p = layer.points[i];
    std::memcpy(at, p.data(), 12);  // x, y, z float32, little-endian as the schema says
    const render::Rgba c = layer.colors.empty()       ? render::Rgba{}
                           : layer.colors.size() == 1 ? layer.colors.front()
                                                      : layer.colors[i];
    at[12] = static_cast<char>(Channel(c.r));
    at[13] = static_cast<char>(Channel(c.g));
    at[14] = static_cast<char>(Channel(c.b));
    at[15] = static_cast<char>(Channel(c.a));
  }
  ordered_json fields = ordered_json::array();
  const std::pair<const char*, int> layout[] = {{"x", 7},     {"y", 7},    {"z", 7},    {"red", 1},
                                                {"green", 1}, {"blue", 1}, {"alpha", 1}};
  int offset = 0;
  for (const auto& [name, type] : layout) {
    fields.push_back({{"name", name}, {"offset", offset}, {"type", type}});
    offset += type == 7 ? 4 : 1;
  }
  return ordered_json{
      {"timestamp", Stamp(t_ns)}, {"frame_id", frame}, {"pose", PoseJson(core::Pose::Identity())},
      {"point_stride", kStride},  {"fields", fields},  {"data", Base64(data)}}
      .dump();
}

std::string RawImageJson(uint64_t t_ns, const std::string& frame, const core::DepthImage& image) {
  image.Validate();
  std::string data(image.depth.size() * 2, '\0');
  for (size_t i = 0; i < image.depth.size(); ++i) {
    data[2 * i] = static_cast<char>(image.depth[i] & 0xFF);
    data[2 * i + 1] = static_cast<char>(image.depth[i] >> 8);
  }
  return ordered_json{{"timestamp", Stamp(t_ns)},    {"frame_id", frame},
                      {"width", image.camera.width}, {"height", image.camera.height},
                      {"encoding", "16UC1"},         {"step", image.camera.width * 2},
                      {"data", Base64(data)}}
      .dump();
}

std::string CameraCalibrationJson(uint64_t t_ns, const std::string& frame,
                                  const core::PinholeCamera& c) {
  c.Validate();
  return ordered_json{{"timestamp", Stamp(t_ns)},
                      {"frame_id", frame},
                      {"width", c.width},
                      {"height", c.height},
                      {"distortion_model", "plumb_bob"},
                      {"D", {0, 0, 0, 0, 0}},
                      {"K", {c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1}},
                      {"R", {1, 0, 0, 0, 1, 0, 0, 0, 1}},
                      {"P", {c.fx, 0, c.cx, 0, 0, c.fy, c.cy, 0, 0, 0, 1, 0}}}
      .dump();
}

std::string FrameTransformsJson(uint64_t t_ns, const std::vector<Transform>& transforms) {
  ordered_json list = ordered_json::array();
  for (const auto& t : transforms) {
    const auto pose = PoseJson(t.X_PC);
    list.push_back({{"timestamp", Stamp(t_ns)},
                    {"parent_frame_id", t.parent},
                    {"child_frame_id", t.child},
                    {"translation", pose["position"]},
                    {"rotation", pose["orientation"]}});
  }
  return ordered_json{{"transforms", list}}.dump();
}

std::string Category(const std::string& item_name) {
  size_t end = item_name.size();
  while (end > 0 && std::isdigit(static_cast<unsigned char>(item_name[end - 1]))) --end;
  if (end == item_name.size() || end == 0 || item_name[end - 1] != ' ') return item_name;
  return item_name.substr(0, end - 1);
}

std::map<std::string, std::string> SceneUpdatesJson(uint64_t t_ns, const std::string& frame,
                                                    const render::Scene& scene,
                                                    const std::vector<std::string>& categories) {
  std::map<std::string, ordered_json> entities;
  for (const auto& c : categories) entities[c] = ordered_json::array();
  // an entity's id is its item's name, numbered from the second item of that name on ("part",
  // "part #2", …): ids must be unique on a topic
  std::map<std::string, int> named;
  auto id_of = [&](const std::string& name) {
    const int n = ++named[name];
    return n == 1 ? name : name + " #" + std::to_string(n);
  };
  for (const auto& m : scene.meshes) {
    if (!m.mesh) continue;
    auto e = Entity(t_ns, frame, id_of(m.name));
    ordered_json tri = {{"pose", PoseJson(m.X_WM)},
                        {"points", ordered_json::array()},
                        {"color", ColorJson(m.color)},
                        {"colors", ordered_json::array()},
                        {"indices", ordered_json::array()}};
    for (const auto& v : m.mesh->vertices) tri["points"].push_back(PointJson(v));
    for (const auto& f : m.mesh->faces) {
      for (int k = 0; k < 3; ++k) tri["indices"].push_back(f[k]);
    }
    e["triangles"].push_back(std::move(tri));
    entities[Category(m.name)].push_back(std::move(e));
  }
  for (const auto& b : scene.boxes) {
    auto e = Entity(t_ns, frame, id_of(b.name));
    const core::Pose X_WB = b.X_WF * Eigen::Translation3d(0.5 * (b.box_F.lo + b.box_F.hi));
    const Eigen::Vector3d size = b.box_F.hi - b.box_F.lo;
    e["cubes"].push_back({{"pose", PoseJson(X_WB)},
                          {"size", {{"x", size.x()}, {"y", size.y()}, {"z", size.z()}}},
                          {"color", ColorJson(b.fill)}});
    e["lines"].push_back(LineList(render::BoxEdges(b.box_F, b.X_WF), {b.edge}, 1));
    entities[Category(b.name)].push_back(std::move(e));
  }
  for (const auto& l : scene.lines) {
    auto e = Entity(t_ns, frame, id_of(l.name));
    e["lines"].push_back(LineList(l.ends, l.colors, l.width_px));
    entities[Category(l.name)].push_back(std::move(e));
  }
  std::map<std::string, std::string> out;
  for (auto& [category, list] : entities) {
    ordered_json deletions = ordered_json::array();
    deletions.push_back({{"timestamp", Stamp(t_ns)}, {"type", 1}, {"id", ""}});
    out[category] = ordered_json{{"deletions", deletions}, {"entities", std::move(list)}}.dump();
  }
  return out;
}

}  // namespace binpick::app::foxglove
