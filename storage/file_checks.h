#pragma once
/// @file
/// Checks of cloud and mesh files before PCL's and VTK's readers see them: those readers trust
/// the counts in a header (they allocate for them, index by them, or read past a truncated
/// body), and fuzzing found each of those (scripts/fuzz.sh, tests/storage/cloud_io_test.cc).
/// Internal to binpick_storage; no third-party types.

#include <cstddef>
#include <string>
#include <string_view>

namespace binpick::storage::internal {

/// A whole number in [0, 10⁸] written as `word`, or −1.
double Count(const std::string& word);
/// The next line of `b` from `at` (without its newline or carriage return), moving `at` past
/// it; false at the end.
bool NextLine(std::string_view b, size_t& at, std::string& line);

/// An empty string when a PLY file's header is well formed (format, elements with whole
/// counts up to 10⁸, properties of known types, lists only of vertex_indices or vertex_index)
/// and its body holds what the header declares
/// (every value of an ASCII body; the bytes of a binary body without lists); else why not.
std::string CheckPly(std::string_view bytes);
/// The same for a PCD file: FIELDS, SIZE, TYPE and COUNT of one length, WIDTH × HEIGHT =
/// POINTS, and a body (ascii, binary or binary_compressed) that holds them.
std::string CheckPcd(std::string_view bytes);
/// The same for an STL file: a binary one (as VTK tells binary from ASCII) holds the triangles
/// its count declares.
std::string CheckStl(std::string_view bytes);

}  // namespace binpick::storage::internal
