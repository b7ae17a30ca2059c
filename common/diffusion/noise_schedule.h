// Cosine variance schedule (Nichol & Dhariwal, s = 0.008) and the DDIM
// timestep subsequence, in double precision.
#ifndef DEHP_COMMON_DIFFUSION_NOISE_SCHEDULE_H_
#define DEHP_COMMON_DIFFUSION_NOISE_SCHEDULE_H_

#include <vector>

namespace dehp::diffusion {

struct NoiseSchedule {
  int num_steps = 0;                        // T
  std::vector<double> betas;                // beta_t, t = 0..T-1, clipped to [0, 0.999]
  std::vector<double> alphas;               // 1 - beta_t
  std::vector<double> alphas_cumprod;       // abar_t = prod_{s<=t} alpha_s
  std::vector<double> alphas_cumprod_prev;  // abar_{t-1}, with abar_{-1} = 1

  // abar(i) = cos^2(((i / T) + s) / (1 + s) * pi / 2) / abar(0), i = 0..T;
  // beta_t = 1 - abar(t + 1) / abar(t).
  static NoiseSchedule Cosine(int num_steps, double s = 0.008);

  // DDIM timesteps, descending: (K - 1 - i) * (T / K), i = 0..K-1;
  // [80, 60, 40, 20, 0] for T = 100, K = 5.
  std::vector<int> DdimTimesteps(int ddim_steps) const;
};

}  // namespace dehp::diffusion

#endif  // DEHP_COMMON_DIFFUSION_NOISE_SCHEDULE_H_
