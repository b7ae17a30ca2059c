// Portable, seedable random numbers. std::normal_distribution differs between
// standard libraries, so draws are defined here: xoshiro256** for bits,
// Box-Muller for Gaussians. Streams derived from (seed, stream) are
// independent for practical purposes and do not depend on thread count.
#ifndef DEHP_COMMON_RNG_H_
#define DEHP_COMMON_RNG_H_

#include <array>
#include <cstdint>

namespace dehp {

class Rng {
 public:
  explicit Rng(uint64_t seed, uint64_t stream = 0);

  uint64_t NextU64();
  // Uniform in [0, 1) with 53 random bits.
  double Uniform();
  // Uniform integer in [0, n); n > 0.
  uint64_t UniformInt(uint64_t n);
  // Standard normal.
  double Normal();

  // Full state, for checkpoints: 4 words of xoshiro, then the cached normal
  // (bit pattern) and whether it is valid.
  std::array<uint64_t, 6> State() const;
  void SetState(const std::array<uint64_t, 6>& state);

 private:
  std::array<uint64_t, 4> s_;
  double cached_normal_ = 0.0;
  bool has_cached_ = false;
};

}  // namespace dehp

#endif  // DEHP_COMMON_RNG_H_
