#pragma once
/// @file
/// Numbers read from a person's text (an option, a script line, a URL parameter): the whole
/// text must be the number, so "12abc", "", " 3" and "1e999" are not numbers. One parser for
/// the command line, the GUI and the cell URL.

#include <cstdint>
#include <optional>
#include <string_view>

namespace binpick::core {

/// The finite number the whole of `text` spells (decimal or exponent notation); nullopt
/// otherwise.
std::optional<double> ParseNumber(std::string_view text);

/// The integer the whole of `text` spells (an optional sign, then decimal digits, within
/// int64_t); nullopt otherwise.
std::optional<int64_t> ParseWholeNumber(std::string_view text);

}  // namespace binpick::core
