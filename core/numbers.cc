#include "core/numbers.h"

#include <charconv>
#include <cmath>
#include <system_error>

namespace binpick::core {

std::optional<double> ParseNumber(std::string_view text) {
  // from_chars takes no '+'; a sign after it is no number
  if (text.starts_with('+') && !text.substr(1).starts_with('-')) text.remove_prefix(1);
  double v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size() || !std::isfinite(v))
    return std::nullopt;
  return v;
}

std::optional<int64_t> ParseWholeNumber(std::string_view text) {
  if (text.starts_with('+') && !text.substr(1).starts_with('-')) text.remove_prefix(1);
  int64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return v;
}

}  // namespace binpick::core
