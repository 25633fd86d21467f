#include "storage/file_checks.h"

#include "storage/ply_mesh.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <map>
#include <set>
#include <sstream>
#include <vector>

namespace binpick::storage::internal {
namespace {

constexpr double kMaxCount = 1e8;  // elements, points: far beyond any cloud or part mesh

// whitespace-separated numbers of `body`, counted up to `needed`
bool HoldsNumbers(std::string_view body, double needed) {
  std::istringstream in{std::string(body)};
  std::string token;
  double have = 0;
  while (have < needed && in >> token) {
    char* end = nullptr;
    std::strtod(token.c_str(), &end);
    if (*end != '\0') return false;
    ++have;
  }
  return have >= needed;
}

// a header line as an error message shows it: 40 characters, non-printable ones as ?
std::string Printable(std::string_view line) {
  std::string out;
  for (const char c : line.substr(0, 40)) {
    out += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  }
  return out + (line.size() > 40 ? "…" : "");
}

}  // namespace

double Count(const std::string& word) {
  char* end = nullptr;
  const double v = std::strtod(word.c_str(), &end);
  if (word.empty() || *end != '\0' || !(v >= 0 && v <= kMaxCount) || v != std::floor(v)) return -1;
  return v;
}

// the next line of `b` from `at` (without its newline); false at the end
bool NextLine(std::string_view b, size_t& at, std::string& line) {
  if (at >= b.size()) return false;
  const size_t end = b.find('\n', at);
  line =
      std::string(b.substr(at, end == std::string_view::npos ? std::string_view::npos : end - at));
  if (!line.empty() && line.back() == '\r') line.pop_back();
  at = end == std::string_view::npos ? b.size() : end + 1;
  return true;
}

std::string CheckPly(std::string_view b) {
  PlyHeader h;
  if (std::string bad = ParsePlyHeader(b, &h); !bad.empty()) return bad;
  for (const PlyElement& el : h.elements) {
    for (const PlyProperty& p : el.properties) {
      // VTK read a face list of another name through a bad pointer (found by fuzzing); PCL's
      // reader is given no list it has not been seen to read
      if (p.list && p.name != "vertex_indices" && p.name != "vertex_index")
        return "a PLY list property '" + p.name + "' (only vertex_indices or vertex_index)";
    }
  }
  const std::string_view body = b.substr(h.body);
  if (h.format != PlyHeader::Format::kAscii) {
    // lists make a binary body's size data-dependent: check the fixed-size elements only
    double bytes = 0;
    for (const PlyElement& el : h.elements) {
      if (std::any_of(el.properties.begin(), el.properties.end(),
                      [](const PlyProperty& p) { return p.list; }))
        return "";
      double per = 0;
      for (const PlyProperty& p : el.properties) per += static_cast<double>(SizeOf(p.type));
      bytes += per * el.count;
    }
    if (bytes > static_cast<double>(body.size()))
      return "a binary PLY body of " + std::to_string(body.size()) +
             " bytes, shorter than its header declares";
    return "";
  }
  std::istringstream in{std::string(body)};
  std::string token;
  const auto number = [&](double* v) {
    if (!(in >> token)) return false;
    char* end = nullptr;
    *v = std::strtod(token.c_str(), &end);
    return *end == '\0';
  };
  for (const PlyElement& el : h.elements) {
    for (double i = 0; i < el.count; ++i) {
      for (const PlyProperty& p : el.properties) {
        double v = 0;
        if (!number(&v))
          return "an ASCII PLY body that ends or breaks before its header's elements do";
        if (!p.list) continue;
        if (!(v >= 0 && v <= 1000 && v == std::floor(v))) return "an ASCII PLY list of bad length";
        for (int k = 0; k < static_cast<int>(v); ++k) {
          double item = 0;
          if (!number(&item)) return "an ASCII PLY body that ends inside a list";
        }
      }
    }
  }
  return "";
}

std::string CheckPcd(std::string_view b) {
  std::map<std::string, std::vector<std::string>> h;
  size_t at = 0;
  std::string line;
  // PCL matches a header line by its first letters ("DATA…" is DATA) and reads the values that
  // follow without checking they are there: each line must be one key, once, with values
  static const std::set<std::string> kKeys = {"VERSION",   "FIELDS", "COLUMNS", "SIZE",
                                              "TYPE",      "COUNT",  "WIDTH",   "HEIGHT",
                                              "VIEWPOINT", "POINTS", "DATA"};
  while (NextLine(b, at, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream in(line);
    std::string key, v;
    in >> key;
    if (!kKeys.count(key) || std::isspace(static_cast<unsigned char>(line[0])))
      return "a PCD header line '" + Printable(line) + "'";
    if (h.count(key)) return "a PCD header with two " + key + " lines";
    std::vector<std::string> values;
    while (in >> v) values.push_back(v);
    h[key] = values;
    if (key == "DATA") break;
  }
  for (const char* key : {"FIELDS", "SIZE", "TYPE", "WIDTH", "HEIGHT", "POINTS", "DATA"}) {
    if (!h.count(key) || h[key].empty()) return std::string("a PCD header without ") + key;
  }
  const size_t n = h["FIELDS"].size();
  if (h["SIZE"].size() != n || h["TYPE"].size() != n ||
      (h.count("COUNT") && h["COUNT"].size() != n))
    return "a PCD header whose FIELDS, SIZE, TYPE and COUNT differ in length";
  double point_bytes = 0, values = 0;
  for (size_t k = 0; k < n; ++k) {
    const std::string& size = h["SIZE"][k];
    const std::string& type = h["TYPE"][k];
    const double count = h.count("COUNT") ? Count(h["COUNT"][k]) : 1;
    if ((size != "1" && size != "2" && size != "4" && size != "8") ||
        (type != "F" && type != "I" && type != "U") || !(count >= 1 && count <= 1000))
      return "a PCD field " + h["FIELDS"][k] + " of bad SIZE, TYPE or COUNT";
    point_bytes += std::stod(size) * count;
    values += count;
  }
  const double w = Count(h["WIDTH"][0]), ht = Count(h["HEIGHT"][0]), p = Count(h["POINTS"][0]);
  if (w < 0 || ht < 0 || p < 0 || w * ht != p)
    return "a PCD header whose WIDTH x HEIGHT is not its POINTS";
  const std::string& data = h["DATA"][0];
  const std::string_view body = b.substr(at);
  if (data == "ascii") {
    if (!HoldsNumbers(body, p * values))
      return "an ASCII PCD body that ends or breaks before its POINTS do";
  } else if (data == "binary") {
    if (p * point_bytes > static_cast<double>(body.size()))
      return "a binary PCD body shorter than its POINTS";
  } else if (data == "binary_compressed") {
    if (body.size() < 8) return "a compressed PCD body without its sizes";
    uint32_t packed = 0, unpacked = 0;
    for (int k = 0; k < 4; ++k) {
      packed |= static_cast<uint32_t>(static_cast<unsigned char>(body[static_cast<size_t>(k)]))
                << (8 * k);
      unpacked |=
          static_cast<uint32_t>(static_cast<unsigned char>(body[static_cast<size_t>(4 + k)]))
          << (8 * k);
    }
    if (packed > body.size() - 8 || unpacked != p * point_bytes)
      return "a compressed PCD body whose sizes do not match its header";
  } else {
    return "a PCD DATA line '" + data + "'";
  }
  return "";
}

std::string CheckStl(std::string_view b) {
  // VTK takes a file as binary when over 5 % of its first 256 bytes are not text
  const size_t head = std::min<size_t>(256, b.size());
  const auto binary_bytes =
      std::count_if(b.begin(), b.begin() + static_cast<long>(head), [](char ch) {
        const auto c = static_cast<unsigned char>(ch);
        return c > 127 || (c < 32 && c != '\t' && c != '\n' && c != '\r' && c != '\f');
      });
  const size_t start = b.find_first_not_of(" \t\r\n");
  const bool says_ascii = start != std::string_view::npos && b.substr(start, 5) == "solid";
  if (says_ascii && static_cast<double>(binary_bytes) <= 0.05 * static_cast<double>(head))
    return "";
  if (b.size() < 84) return "a binary STL of " + std::to_string(b.size()) + " bytes (at least 84)";
  uint32_t n = 0;
  for (int k = 0; k < 4; ++k)
    n |= static_cast<uint32_t>(static_cast<unsigned char>(b[80 + static_cast<size_t>(k)]))
         << (8 * k);
  if (84 + 50 * static_cast<uint64_t>(n) > b.size()) {
    return "a binary STL that declares " + std::to_string(n) + " triangles in " +
           std::to_string(b.size()) + " bytes";
  }
  return "";
}

}  // namespace binpick::storage::internal
