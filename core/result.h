#pragma once
/// @file
/// Result<T>: a value or the reason it could not be had, for expected failures (a missing
/// file, an unreadable cloud). Bad arguments throw instead; broken invariants abort.

#include <optional>
#include <string>
#include <utility>

#include "core/error.h"

namespace binpick::core {

/// The empty value of a Result that carries only success or an error.
struct Unit {};

template <typename T>
class Result {
 public:
  static Result Ok(T value) { return Result(std::move(value), {}); }
  static Result Error(std::string message) { return Result(std::nullopt, std::move(message)); }

  bool ok() const { return value_.has_value(); }
  explicit operator bool() const { return ok(); }
  /// The value. Aborts when !ok(): check first.
  const T& value() const& {
    BINPICK_DEMAND(ok());
    return *value_;
  }
  T&& value() && {
    BINPICK_DEMAND(ok());
    return std::move(*value_);
  }
  /// Why there is no value (empty when ok()).
  const std::string& error() const { return error_; }

 private:
  Result(std::optional<T> value, std::string error)
      : value_(std::move(value)), error_(std::move(error)) {}
  std::optional<T> value_;
  std::string error_;
};

}  // namespace binpick::core
