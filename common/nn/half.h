// IEEE 754 binary16 ("half") conversions, for policy weights stored at half
// precision (dehp.v1.Tensor.data_f16). Portable scalar code, the same bits on
// every machine: float to half rounds to nearest, ties to even (as F16C's
// vcvtps2ph with rounding mode 0), keeps signed zeros and subnormals, turns
// magnitudes of 65520 and above into infinity and NaN into a quiet NaN; half to
// float is exact.
#ifndef DEHP_COMMON_NN_HALF_H_
#define DEHP_COMMON_NN_HALF_H_

#include <cstdint>

namespace dehp::nn {

uint16_t FloatToHalf(float f);
float HalfToFloat(uint16_t h);

}  // namespace dehp::nn

#endif  // DEHP_COMMON_NN_HALF_H_
