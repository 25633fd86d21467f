#pragma once
/// @file
/// Little-endian byte writer and bounds-checked reader for the model format. Internal.

#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include "core/discriminator.h"

namespace binpick::core::internal {

class ByteWriter {
 public:
  template <typename T>
  void Put(T value) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const uint8_t*>(&value);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  void PutBytes(std::span<const uint8_t> b) { bytes_.insert(bytes_.end(), b.begin(), b.end()); }
  std::vector<uint8_t>& bytes() { return bytes_; }

 private:
  std::vector<uint8_t> bytes_;
};

class ByteReader {
 public:
  explicit ByteReader(std::span<const uint8_t> bytes) : bytes_(bytes) {}
  template <typename T>
  T Get(const char* what) {
    static_assert(std::is_trivially_copyable_v<T>);
    if (bytes_.size() - offset_ < sizeof(T)) {
      throw ModelFormatError(std::string("model is truncated: no room for ") + what);
    }
    T value;
    std::memcpy(&value, bytes_.data() + offset_, sizeof(T));
    offset_ += sizeof(T);
    return value;
  }
  std::size_t remaining() const { return bytes_.size() - offset_; }

 private:
  std::span<const uint8_t> bytes_;
  std::size_t offset_ = 0;
};

/// Wraps `model`'s payload in the model envelope (magic, version, kind, decision threshold,
/// extra feature set (version 3), length, CRC-32).
std::vector<uint8_t> WrapModel(const Discriminator& model, const std::vector<uint8_t>& payload);

void PutLayout(ByteWriter& w, const FeatureLayout& layout);
FeatureLayout GetLayout(ByteReader& r);

}  // namespace binpick::core::internal
