#pragma once
/// @file
/// binpick's PLY triangle-mesh reader (storage/mesh_io.cc reads `.ply` meshes through it).
/// Internal to binpick_storage; no third-party types.

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "core/geometry.h"
#include "core/result.h"

namespace binpick::storage::internal {

/// A PLY scalar type.
enum class Type { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };
/// Its size in bytes.
size_t SizeOf(Type t);

/// One property of a PLY element: a scalar, or a list (its count's and its items' types).
struct PlyProperty {
  std::string name;
  Type type = Type::kFloat32;       ///< of a scalar; of a list's count (an integer type)
  Type item_type = Type::kFloat32;  ///< of a list's items
  bool list = false;
};

/// One element of a PLY header: its name, count (a whole number up to 10⁸) and properties.
struct PlyElement {
  std::string name;
  double count = 0;
  std::vector<PlyProperty> properties;
};

/// A PLY file's header.
struct PlyHeader {
  enum class Format { kAscii, kLittle, kBig } format = Format::kAscii;
  std::vector<PlyElement> elements;
  size_t body = 0;  ///< the offset of the body in the file [bytes]
};

/// Parses the header of a PLY file into `h`: an empty string, or why it is not one (no `ply`
/// line, no `end_header`, a format other than ascii or binary of version 1.0, an element
/// count that is not a whole number up to 10⁸, an unknown type, a property before any element).
std::string ParsePlyHeader(std::string_view bytes, PlyHeader* h);

/// The triangles of a PLY file's `face` element (its `vertex_indices` or `vertex_index`
/// lists, polygons split into fans) over the scalar x, y, z of its `vertex` element, in the
/// file's units. ASCII, binary little- or big-endian; other elements and properties are read
/// past. An error value naming what is wrong: a bad header, a body that ends early, a
/// non-finite value, a list longer than 1,000, a face naming a vertex that does not exist, no
/// triangle.
core::Result<core::TriangleMesh> ParsePlyMesh(std::string_view bytes);

}  // namespace binpick::storage::internal
