// Seeded random streams. Every parallel task derives its own stream from
// (run seed, task index) with StreamSeed, so results never depend on thread count.
// The generator is xoshiro256++ seeded through splitmix64; distributions are written
// here (not <random>'s) so that numbers are identical across standard libraries.
#pragma once

#include <cmath>
#include <cstdint>
#include <span>

namespace advshield {

/// splitmix64 step: a well-mixed 64-bit value from `x` (advances x).
inline uint64_t SplitMix64(uint64_t& x) {
  uint64_t z = (x += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

/// Seed of the independent stream number `index` of a run seeded with `seed`.
inline uint64_t StreamSeed(uint64_t seed, uint64_t index) {
  uint64_t x = seed ^ 0x6A09E667F3BCC909ULL;
  uint64_t a = SplitMix64(x);
  x = a ^ (index * 0xD1342543DE82EF95ULL + 0x2545F4914F6CDD1DULL);
  SplitMix64(x);
  return SplitMix64(x);
}

/// xoshiro256++ generator with uniform and normal draws.
class Rng {
 public:
  explicit Rng(uint64_t seed = 0) { Seed(seed); }

  void Seed(uint64_t seed) {
    uint64_t x = seed;
    for (auto& s : s_) s = SplitMix64(x);
    has_spare_ = false;
  }

  /// Next raw 64-bit value.
  uint64_t Next() {
    const uint64_t result = Rotl(s_[0] + s_[3], 23) + s_[0];
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return result;
  }

  /// Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  /// Uniform integer in [0, n), n > 0 (Lemire's multiply-shift, negligible bias for n << 2^64).
  uint64_t Below(uint64_t n) { return static_cast<uint64_t>((static_cast<unsigned __int128>(Next()) * n) >> 64); }
  /// Standard normal (polar Box-Muller, caches the second value).
  double Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u, v, s;
    do {
      u = 2.0 * Uniform() - 1.0;
      v = 2.0 * Uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double m = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * m;
    has_spare_ = true;
    return u * m;
  }
  /// Fills `out` with uniform draws in [low_i, high_i).
  template <typename Lo, typename Hi>
  void UniformBox(const Lo& low, const Hi& high, std::span<double> out) {
    for (size_t i = 0; i < out.size(); ++i) out[i] = Uniform(low[i], high[i]);
  }

 private:
  static uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace advshield
