#pragma once
/// @file
/// Little-endian byte writer and bounds-checked reader for the model format and the pose
/// estimator's view database. Internal.

#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include "core/discriminator.h"

namespace binpick::core::internal {

/// What the writer and reader copy as bytes: trivially copyable types, and plain
/// aggregates of them such as Eigen's fixed-size vectors (whose copy constructors are
/// user-provided but copy their coefficients only).
template <typename T>
inline constexpr bool kPlainBytes =
    std::is_standard_layout_v<T>&& std::is_trivially_destructible_v<T>;

class ByteWriter {
 public:
  template <typename T>
  void Put(const T& value) {
    static_assert(kPlainBytes<T>);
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
  /// `kind` names what the bytes are in the error of a read past their end.
  explicit ByteReader(std::span<const uint8_t> bytes, const char* kind = "model")
      : bytes_(bytes), kind_(kind) {}
  template <typename T>
  T Get(const char* what) {
    static_assert(kPlainBytes<T>);
    T value;
    std::memcpy(static_cast<void*>(&value), GetBytes(sizeof(T), what).data(), sizeof(T));
    return value;
  }
  /// The next n bytes. @throws ModelFormatError naming `what` when fewer remain.
  std::span<const uint8_t> GetBytes(std::size_t n, const char* what) {
    if (bytes_.size() - offset_ < n) Truncated(what);
    const std::span<const uint8_t> b = bytes_.subspan(offset_, n);
    offset_ += n;
    return b;
  }
  std::size_t remaining() const { return bytes_.size() - offset_; }
  /// @throws ModelFormatError: the bytes end before `what`.
  [[noreturn]] void Truncated(const char* what) const {
    throw ModelFormatError(std::string(kind_) + " is truncated: no room for " + what);
  }

 private:
  std::span<const uint8_t> bytes_;
  const char* kind_;
  std::size_t offset_ = 0;
};

/// Writes v's size (uint64) and its elements' bytes.
template <typename T>
void PutVector(ByteWriter& w, const std::vector<T>& v) {
  static_assert(kPlainBytes<T>);
  w.Put<uint64_t>(v.size());
  w.PutBytes({reinterpret_cast<const uint8_t*>(v.data()), v.size() * sizeof(T)});
}

/// Reads what PutVector wrote. @throws ModelFormatError naming `what` when truncated.
template <typename T>
std::vector<T> GetVector(ByteReader& r, const char* what) {
  static_assert(kPlainBytes<T>);
  const auto n = r.Get<uint64_t>(what);
  if (n > r.remaining() / sizeof(T)) r.Truncated(what);
  const std::span<const uint8_t> b = r.GetBytes(static_cast<std::size_t>(n) * sizeof(T), what);
  std::vector<T> v(static_cast<std::size_t>(n));
  if (!b.empty()) std::memcpy(static_cast<void*>(v.data()), b.data(), b.size());
  return v;
}

/// Wraps `model`'s payload in the model envelope (magic, version, kind, decision threshold,
/// extra feature set (version 3), length, CRC-32).
std::vector<uint8_t> WrapModel(const Discriminator& model, const std::vector<uint8_t>& payload);

void PutLayout(ByteWriter& w, const FeatureLayout& layout);
FeatureLayout GetLayout(ByteReader& r);

}  // namespace binpick::core::internal
