#include "common/diffusion/noise_schedule.h"

#include <algorithm>
#include <cmath>

namespace dehp::diffusion {

NoiseSchedule NoiseSchedule::Cosine(int num_steps, double s) {
  NoiseSchedule out;
  out.num_steps = num_steps;
  std::vector<double> abar(num_steps + 1);
  for (int i = 0; i <= num_steps; ++i) {
    const double c = std::cos(((static_cast<double>(i) / num_steps) + s) / (1.0 + s) * M_PI * 0.5);
    abar[i] = c * c;
  }
  const double a0 = abar[0];
  for (double& a : abar) a /= a0;
  double cum = 1.0;
  for (int t = 0; t < num_steps; ++t) {
    const double beta = std::clamp(1.0 - abar[t + 1] / abar[t], 0.0, 0.999);
    out.betas.push_back(beta);
    out.alphas.push_back(1.0 - beta);
    out.alphas_cumprod_prev.push_back(cum);
    cum *= 1.0 - beta;
    out.alphas_cumprod.push_back(cum);
  }
  return out;
}

std::vector<int> NoiseSchedule::DdimTimesteps(int ddim_steps) const {
  const int ratio = num_steps / ddim_steps;
  std::vector<int> out;
  for (int i = 0; i < ddim_steps; ++i) out.push_back((ddim_steps - 1 - i) * ratio);
  return out;
}

}  // namespace dehp::diffusion
