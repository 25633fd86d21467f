#pragma once
/// @file
/// Deterministic random helpers. The standard library's distributions differ between
/// implementations; these do not, so the same seed gives the same models and data everywhere.
/// Every caller passes its own generator: nothing in binpick draws from a global source.

#include <cstddef>
#include <cstdint>
#include <random>
#include <span>
#include <utility>

namespace binpick::core {

/// The generator used throughout binpick (std::mt19937_64's output sequence is fixed by the
/// standard).
using Rng = std::mt19937_64;

/// SplitMix64 step: mixes `x` into a well-spread 64-bit value. Used to derive independent
/// seeds (for example one per tree) from one seed.
uint64_t SplitMix64(uint64_t x);

/// A uniform integer in [0, n) by rejection (no modulo bias). @pre n > 0.
uint64_t UniformIndex(Rng& rng, uint64_t n);

/// A uniform double in [0, 1) built from the top 53 bits of one draw.
double UniformUnit(Rng& rng);

/// A uniform double in [lo, hi).
inline double UniformReal(Rng& rng, double lo, double hi) {
  return lo + (hi - lo) * UniformUnit(rng);
}

/// A standard normal deviate (Box-Muller on two UniformUnit draws).
double StandardNormal(Rng& rng);

/// Fisher-Yates shuffle of `values` with `rng`.
template <typename T>
void Shuffle(std::span<T> values, Rng& rng) {
  for (std::size_t i = values.size(); i > 1; --i) {
    const std::size_t j = static_cast<std::size_t>(UniformIndex(rng, i));
    std::swap(values[i - 1], values[j]);
  }
}

}  // namespace binpick::core
