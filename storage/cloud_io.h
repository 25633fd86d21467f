#pragma once
/// @file
/// Point clouds and meshes in the ecosystem's formats: PCD (ascii, binary, binary_compressed)
/// and PLY clouds through PCL's readers; STL and PLY meshes through VTK's. PCL and VTK stay in
/// the .cc files.

#include <cstdint>
#include <filesystem>
#include <span>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "core/geometry.h"
#include "core/result.h"

namespace binpick::storage {

/// Reads x, y, z of every point of a .pcd or .ply file [m]. Organised clouds keep their NaN
/// holes (CloudIndex skips them).
core::Result<std::vector<Eigen::Vector3f>> ReadCloud(const std::filesystem::path& path);

/// Writes a PCD file: binary_compressed by default, ascii when `ascii`.
core::Result<core::Unit> WriteCloudPcd(const std::filesystem::path& path,
                                       const std::vector<Eigen::Vector3f>& points,
                                       bool ascii = false);

/// Reads a triangle mesh from .stl (ascii or binary) or .ply; polygons are triangulated.
core::Result<core::TriangleMesh> ReadMesh(const std::filesystem::path& path);

/// Parses mesh bytes as stored in a trial store (`format` "stl" or "ply"); an error value for
/// an unknown format or bytes that do not parse.
core::Result<core::TriangleMesh> ParseMesh(std::string_view format, std::span<const uint8_t> bytes);

/// Writes a binary STL file.
core::Result<core::Unit> WriteMeshStl(const std::filesystem::path& path,
                                      const core::TriangleMesh& mesh);

}  // namespace binpick::storage
