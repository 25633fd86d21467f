#include "core/random.h"

#include <cmath>

#include "core/error.h"

namespace binpick::core {

uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

uint64_t UniformIndex(Rng& rng, uint64_t n) {
  BINPICK_DEMAND(n > 0);
  // reject the top partial block so that every residue is equally likely
  const uint64_t limit = UINT64_MAX - (UINT64_MAX % n);
  uint64_t draw = rng();
  while (draw >= limit) draw = rng();
  return draw % n;
}

double UniformUnit(Rng& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

double StandardNormal(Rng& rng) {
  // 1 - u keeps the logarithm's argument in (0, 1]
  const double u1 = 1.0 - UniformUnit(rng);
  const double u2 = UniformUnit(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

}  // namespace binpick::core
