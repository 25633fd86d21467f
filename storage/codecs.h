#pragma once
/// @file
/// Compact lossless encodings of sensor data for the store: depth images as 16-bit PNG
/// (libpng) and point clouds as byte-shuffled, zlib-compressed float32 (docs/storage.md).

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/result.h"

namespace binpick::storage {

/// The depth values as a 16-bit grey PNG (Sub filter, Huffman coding; any PNG reader decodes
/// it). `level` is zlib's 0 … 9.
/// @throws std::invalid_argument if the image is invalid.
std::vector<uint8_t> EncodeDepthPng(const core::DepthImage& image, int level = 1);

/// Decodes a 16-bit PNG into image.depth (camera, unit and pose come from elsewhere); an error
/// when the bytes are not a 16-bit single-channel PNG of the camera's size.
core::Result<std::vector<uint16_t>> DecodeDepthPng(std::span<const uint8_t> png,
                                                   const core::PinholeCamera& camera);

/// The points, lossless: magic, count, then zlib over the points' bytes grouped by byte
/// position (all first bytes of x, then all second bytes, …), which compresses float data well.
std::vector<uint8_t> EncodeCloud(std::span<const Eigen::Vector3f> points);

/// Increasing non-negative indices as LEB128 varints of their differences (a segment's points:
/// about one byte each). @throws std::invalid_argument if they are not increasing and >= 0.
std::vector<uint8_t> EncodeIndices(std::span<const int> indices);
/// Decodes EncodeIndices's bytes; an error for truncated or overflowing bytes.
core::Result<std::vector<int>> DecodeIndices(std::span<const uint8_t> bytes);

/// Decodes EncodeCloud's bytes; an error for anything else.
core::Result<std::vector<Eigen::Vector3f>> DecodeCloud(std::span<const uint8_t> bytes);

}  // namespace binpick::storage
