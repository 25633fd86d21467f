#pragma once
/// @file
/// Whole-file reads and atomic writes.

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "core/result.h"

namespace binpick::core {

/// The file's bytes, or why they could not be read.
Result<std::vector<uint8_t>> ReadBinaryFile(const std::filesystem::path& path);
/// The file's text, or why it could not be read.
Result<std::string> ReadTextFile(const std::filesystem::path& path);
/// Writes `bytes` to a temporary file beside `path`, then renames it over `path`: a reader
/// sees the old file or the new one, never half of one.
Result<Unit> WriteFileAtomic(const std::filesystem::path& path, std::span<const uint8_t> bytes);
/// Text variant of WriteFileAtomic.
Result<Unit> WriteTextFileAtomic(const std::filesystem::path& path, const std::string& text);

}  // namespace binpick::core
