#include "common/rng.h"

#include <cmath>
#include <cstring>

namespace dehp {
namespace {

uint64_t SplitMix64(uint64_t* x) {
  uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

}  // namespace

Rng::Rng(uint64_t seed, uint64_t stream) {
  // Mix the stream index through its own SplitMix step so nearby
  // (seed, stream) pairs give unrelated states.
  uint64_t x = seed;
  uint64_t y = stream ^ 0xD1B54A32D192ED03ull;
  x ^= SplitMix64(&y);
  for (uint64_t& w : s_) w = SplitMix64(&x);
}

uint64_t Rng::NextU64() {
  const uint64_t result = Rotl(s_[1] * 5, 7) * 9;
  const uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = Rotl(s_[3], 45);
  return result;
}

double Rng::Uniform() { return static_cast<double>(NextU64() >> 11) * 0x1.0p-53; }

uint64_t Rng::UniformInt(uint64_t n) {
  // Rejection sampling removes the modulo bias.
  const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
  uint64_t r;
  do r = NextU64();
  while (r >= limit);
  return r % n;
}

double Rng::Normal() {
  if (has_cached_) {
    has_cached_ = false;
    return cached_normal_;
  }
  double u1 = Uniform();
  while (u1 <= 0.0) u1 = Uniform();
  const double u2 = Uniform();
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double theta = 2.0 * M_PI * u2;
  cached_normal_ = r * std::sin(theta);
  has_cached_ = true;
  return r * std::cos(theta);
}

std::array<uint64_t, 6> Rng::State() const {
  uint64_t bits;
  std::memcpy(&bits, &cached_normal_, sizeof(bits));
  return {s_[0], s_[1], s_[2], s_[3], bits, has_cached_ ? 1u : 0u};
}

void Rng::SetState(const std::array<uint64_t, 6>& state) {
  for (int i = 0; i < 4; ++i) s_[i] = state[i];
  std::memcpy(&cached_normal_, &state[4], sizeof(cached_normal_));
  has_cached_ = state[5] != 0;
}

}  // namespace dehp
