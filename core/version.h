#pragma once
/// @file
/// binpick's version, from the project's version in the top-level CMakeLists.txt.

namespace binpick::core {

/// The version, "MAJOR.MINOR.PATCH".
const char* Version();

/// "binpick " and the version: what --version prints, reports and new stores record.
const char* VersionString();

}  // namespace binpick::core
