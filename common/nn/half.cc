#include "common/nn/half.h"

#include <cmath>
#include <cstring>

namespace dehp::nn {

uint16_t FloatToHalf(float f) {
  uint32_t x;
  std::memcpy(&x, &f, 4);
  const auto sign = static_cast<uint16_t>((x >> 16) & 0x8000u);
  const uint32_t mag = x & 0x7fffffffu;
  if (mag > 0x7f800000u) return sign | 0x7e00u;   // NaN: quiet, payload dropped
  if (mag >= 0x477ff000u) return sign | 0x7c00u;  // >= 65520 (and inf): infinity
  if (mag >= 0x38800000u) {
    // Normal half: rebias the exponent (127 -> 15), round 13 mantissa bits
    // to nearest even; a carry into the exponent is the right result.
    const uint32_t r = mag - 0x38000000u;
    return sign | static_cast<uint16_t>((r + 0x0fffu + ((r >> 13) & 1u)) >> 13);
  }
  // Below 2^-14: a half subnormal, |f| / 2^-24 rounded to nearest even.
  if (mag < 0x33000000u) return sign;  // below 2^-25 (and 2^-25 itself, a tie) to zero
  const uint32_t e = mag >> 23;        // 102 .. 112
  const uint32_t m = (mag & 0x7fffffu) | 0x800000u;
  const uint32_t shift = 126 - e;  // 14 .. 24
  uint32_t q = m >> shift;
  const uint32_t rem = m & ((1u << shift) - 1);
  const uint32_t halfway = 1u << (shift - 1);
  if (rem > halfway || (rem == halfway && (q & 1u))) ++q;
  return sign | static_cast<uint16_t>(q);
}

float HalfToFloat(uint16_t h) {
  const uint32_t sign = static_cast<uint32_t>(h & 0x8000u) << 16;
  const uint32_t e = (h >> 10) & 0x1fu;
  const uint32_t m = h & 0x3ffu;
  uint32_t x;
  if (e == 0) {
    if (m == 0) {
      x = sign;
    } else {
      const float v = std::ldexp(static_cast<float>(m), -24);  // exact
      std::memcpy(&x, &v, 4);
      x |= sign;
    }
  } else if (e == 31) {
    x = sign | 0x7f800000u | (m << 13);
  } else {
    x = sign | ((e + 112) << 23) | (m << 13);
  }
  float f;
  std::memcpy(&f, &x, 4);
  return f;
}

}  // namespace dehp::nn
