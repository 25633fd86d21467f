// A PLY triangle-mesh reader of binpick's own: VTK 9.1's vtkPLYReader frees a bad pointer on
// headers whose vertex element lacks y or z (found by scripts/fuzz.sh mesh-ply), so meshes are
// read here and VTK reads only STL. The header grammar is Paul Bourke's PLY format: ascii,
// binary_little_endian or binary_big_endian; elements with scalar and list properties.
#include "storage/ply_mesh.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstring>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "storage/file_checks.h"

namespace binpick::storage::internal {
namespace {

using R = core::Result<core::TriangleMesh>;

constexpr double kMaxListLength = 1000;  // vertices of one face

bool ParseType(const std::string& t, Type* out) {
  static const std::map<std::string, Type> types = {
      {"char", Type::kInt8},      {"int8", Type::kInt8},       {"uchar", Type::kUint8},
      {"uint8", Type::kUint8},    {"short", Type::kInt16},     {"int16", Type::kInt16},
      {"ushort", Type::kUint16},  {"uint16", Type::kUint16},   {"int", Type::kInt32},
      {"int32", Type::kInt32},    {"uint", Type::kUint32},     {"uint32", Type::kUint32},
      {"float", Type::kFloat32},  {"float32", Type::kFloat32}, {"double", Type::kFloat64},
      {"float64", Type::kFloat64}};
  const auto it = types.find(t);
  if (it == types.end()) return false;
  *out = it->second;
  return true;
}

}  // namespace

size_t SizeOf(Type t) {
  switch (t) {
    case Type::kInt8:
    case Type::kUint8:
      return 1;
    case Type::kInt16:
    case Type::kUint16:
      return 2;
    case Type::kInt32:
    case Type::kUint32:
    case Type::kFloat32:
      return 4;
    case Type::kFloat64:
      return 8;
  }
  return 0;
}

std::string ParsePlyHeader(std::string_view b, PlyHeader* h) {
  size_t at = 0;
  std::string line;
  if (!NextLine(b, at, line) || line != "ply") return "not a PLY file (no 'ply' line)";
  bool have_format = false;
  for (;;) {
    if (!NextLine(b, at, line)) return "a PLY header without end_header";
    // PCL takes a line's first word after white space, then asserts the line starts with it
    if (!line.empty() && std::isspace(static_cast<unsigned char>(line[0])))
      return "a PLY header line that starts with white space";
    std::istringstream in(line);
    std::string word, a, c, d, e;
    in >> word;
    if (word == "end_header") break;
    if (word == "comment" || word == "obj_info" || word.empty()) continue;
    if (word == "format") {
      if (!(in >> a >> c) || c != "1.0") return "a PLY format line '" + line + "'";
      if (a == "ascii") {
        h->format = PlyHeader::Format::kAscii;
      } else if (a == "binary_little_endian") {
        h->format = PlyHeader::Format::kLittle;
      } else if (a == "binary_big_endian") {
        h->format = PlyHeader::Format::kBig;
      } else {
        return "a PLY format line '" + line + "'";
      }
      have_format = true;
    } else if (word == "element") {
      if (!(in >> a >> c) || (in >> d) || Count(c) < 0)
        return "a PLY element line '" + line + "' (a name and a count up to 1e8)";
      h->elements.push_back({a, Count(c), {}});
    } else if (word == "property") {
      if (h->elements.empty()) return "a PLY property before any element";
      PlyProperty p;
      if (!(in >> a)) return "a PLY property line '" + line + "'";
      if (a == "list") {
        if (!(in >> c >> d >> e) || !ParseType(c, &p.type) || !ParseType(d, &p.item_type) ||
            p.type == Type::kFloat32 || p.type == Type::kFloat64)
          return "a PLY list property line '" + line + "'";
        p.list = true;
        p.name = e;
      } else {
        if (!(in >> c) || !ParseType(a, &p.type)) return "a PLY property line '" + line + "'";
        p.name = c;
      }
      h->elements.back().properties.push_back(p);
    } else {
      return "a PLY header line '" + line + "'";
    }
  }
  if (!have_format) return "a PLY header without a format line";
  h->body = at;
  return "";
}

namespace {

// reads the values of the body one at a time, ASCII or binary
class BodyReader {
 public:
  BodyReader(std::string_view body, PlyHeader::Format format)
      : body_(body),
        format_(format),
        ascii_(std::string(format == PlyHeader::Format::kAscii ? body : "")) {}

  // the next value as a double; false when the body ends or breaks first
  bool Next(Type t, double* v) {
    if (format_ == PlyHeader::Format::kAscii) {
      std::string token;
      if (!(ascii_ >> token)) return false;
      char* end = nullptr;
      *v = std::strtod(token.c_str(), &end);
      return *end == '\0' && std::isfinite(*v);
    }
    const size_t n = SizeOf(t);
    if (at_ + n > body_.size()) return false;
    unsigned char raw[8];
    std::memcpy(raw, body_.data() + at_, n);
    at_ += n;
    const bool swap =
        (format_ == PlyHeader::Format::kBig) != (std::endian::native == std::endian::big);
    if (swap) {
      for (size_t k = 0; k < n / 2; ++k) std::swap(raw[k], raw[n - 1 - k]);
    }
    switch (t) {
      case Type::kInt8:
        *v = static_cast<int8_t>(raw[0]);
        break;
      case Type::kUint8:
        *v = raw[0];
        break;
      case Type::kInt16:
        *v = Load<int16_t>(raw);
        break;
      case Type::kUint16:
        *v = Load<uint16_t>(raw);
        break;
      case Type::kInt32:
        *v = Load<int32_t>(raw);
        break;
      case Type::kUint32:
        *v = Load<uint32_t>(raw);
        break;
      case Type::kFloat32:
        *v = Load<float>(raw);
        break;
      case Type::kFloat64:
        *v = Load<double>(raw);
        break;
    }
    return std::isfinite(*v);
  }

 private:
  template <typename T>
  static double Load(const unsigned char* raw) {
    T x;
    std::memcpy(&x, raw, sizeof(T));
    return static_cast<double>(x);
  }

  std::string_view body_;
  PlyHeader::Format format_;
  std::istringstream ascii_;
  size_t at_ = 0;
};

bool IsIndexList(const PlyProperty& p) {
  return p.list && (p.name == "vertex_indices" || p.name == "vertex_index");
}

}  // namespace

core::Result<core::TriangleMesh> ParsePlyMesh(std::string_view bytes) {
  PlyHeader h;
  if (const std::string bad = ParsePlyHeader(bytes, &h); !bad.empty()) return R::Error(bad);
  const PlyElement* vertex = nullptr;
  int xyz[3] = {-1, -1, -1};
  for (const PlyElement& el : h.elements) {
    if (el.name != "vertex") continue;
    vertex = &el;
    for (size_t k = 0; k < el.properties.size(); ++k) {
      const PlyProperty& p = el.properties[k];
      for (int c = 0; c < 3; ++c) {
        if (!p.list && p.name == std::string(1, static_cast<char>('x' + c)))
          xyz[c] = static_cast<int>(k);
      }
    }
  }
  if (vertex == nullptr) return R::Error("a PLY mesh without a vertex element");
  for (const PlyElement& el : h.elements) {
    if (el.name == "face" && std::none_of(el.properties.begin(), el.properties.end(), IsIndexList))
      return R::Error("a PLY face element without a vertex_indices (or vertex_index) list");
  }
  if (xyz[0] < 0 || xyz[1] < 0 || xyz[2] < 0)
    return R::Error("a PLY vertex element without scalar x, y and z properties");
  BodyReader body(bytes.substr(h.body), h.format);
  core::TriangleMesh mesh;
  const auto vertices = static_cast<double>(vertex->count);
  for (const PlyElement& el : h.elements) {
    const bool is_vertex = &el == vertex, is_face = el.name == "face";
    for (double i = 0; i < el.count; ++i) {
      Eigen::Vector3d v = Eigen::Vector3d::Zero();
      for (size_t k = 0; k < el.properties.size(); ++k) {
        const PlyProperty& p = el.properties[k];
        double value = 0;
        if (!body.Next(p.type, &value))
          return R::Error("a PLY body that ends or breaks inside element '" + el.name + "'");
        if (!p.list) {
          for (int c = 0; c < 3; ++c) {
            if (is_vertex && xyz[c] == static_cast<int>(k)) v[c] = value;
          }
          continue;
        }
        if (!(value >= 0 && value <= kMaxListLength && value == std::floor(value)))
          return R::Error("a PLY list of length " + std::to_string(value) + " in element '" +
                          el.name + "' (0 to 1000)");
        // a face's vertex indices are kept (each checked); any other list is read past
        const bool indices = is_face && IsIndexList(p);
        std::vector<int> ids;
        for (int item_k = 0; item_k < static_cast<int>(value); ++item_k) {
          double item = 0;
          if (!body.Next(p.item_type, &item))
            return R::Error("a PLY body that ends inside a list of element '" + el.name + "'");
          if (!indices) continue;
          if (!(item >= 0 && item < vertices && item == std::floor(item)))
            return R::Error("a PLY face naming vertex " + std::to_string(item) + " of " +
                            std::to_string(static_cast<int64_t>(vertices)));
          ids.push_back(static_cast<int>(item));
        }
        // polygons become triangle fans, as VTK's triangle filter makes them
        for (size_t t = 2; t < ids.size(); ++t) mesh.faces.emplace_back(ids[0], ids[t - 1], ids[t]);
      }
      if (is_vertex) mesh.vertices.push_back(v);
    }
  }
  if (mesh.faces.empty()) return R::Error("a PLY mesh with no triangles");
  return R::Ok(std::move(mesh));
}

}  // namespace binpick::storage::internal
