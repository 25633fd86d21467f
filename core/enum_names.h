#pragma once
/// @file
/// One table per enum of its values and their names, the one place each name is written: the
/// store's columns, the command line's options and messages, and the GUI's combo boxes all
/// read it. A table lists every value, in the order a person should see them.

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/error.h"

namespace binpick::core {

/// The values of enum `E` with their names.
template <typename E, std::size_t N>
struct EnumNames {
  std::array<std::pair<E, std::string_view>, N> entries;

  /// The name of `value`; a value outside the table is an invariant violation (aborts).
  std::string_view Name(E value) const {
    for (const auto& [e, name] : entries) {
      if (e == value) return name;
    }
    BINPICK_DEMAND(false);
    return {};
  }
  /// The value named `name` exactly; nullopt for any other text.
  std::optional<E> Parse(std::string_view name) const {
    for (const auto& [e, n] : entries) {
      if (n == name) return e;
    }
    return std::nullopt;
  }
  /// Every value, in the table's order.
  std::vector<E> Values() const {
    std::vector<E> out;
    for (const auto& entry : entries) out.push_back(entry.first);
    return out;
  }
  /// Every name, in the table's order (for CLI11's IsMember and combo boxes).
  std::vector<std::string> Names() const {
    std::vector<std::string> out;
    for (const auto& entry : entries) out.emplace_back(entry.second);
    return out;
  }
  /// The names for a message: "success, failure or unlabelled".
  std::string Alternatives() const {
    std::string text;
    for (std::size_t k = 0; k < N; ++k) {
      text += k == 0 ? "" : k + 1 == N ? " or " : ", ";
      text += entries[k].second;
    }
    return text;
  }
};

}  // namespace binpick::core
