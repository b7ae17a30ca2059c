// Writes random chunk-GAE and two-hot cases with our results as JSON for
// tools/reference/gae_check.py (the independent Python reference).
//   learner_reference_dump OUT.json
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/dehp/distributional_critic.h"
#include "common/file_io.h"
#include "common/rng.h"
#include "learner/step_discounted_gae.h"

namespace {

std::string List(const std::vector<double>& v) {
  return absl::StrCat("[",
                      absl::StrJoin(v, ", ",
                                    [](std::string* out, double x) {
                                      absl::StrAppend(out, absl::StrFormat("%.17g", x));
                                    }),
                      "]");
}

std::string List(const std::vector<int>& v) {
  return absl::StrCat("[", absl::StrJoin(v, ", "), "]");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT.json\n", argv[0]);
    return 2;
  }
  dehp::Rng rng(2026);
  std::vector<std::string> gae;
  for (int c = 0; c < 40; ++c) {
    const int chunks = c == 0 ? 1 : 1 + static_cast<int>(rng.UniformInt(25));
    const int max_h = c % 3 == 0 ? 1 : 16;
    std::vector<int> horizons;
    std::vector<double> rewards, values;
    for (int k = 0; k < chunks; ++k) {
      horizons.push_back(1 + static_cast<int>(rng.UniformInt(max_h)));
      values.push_back(rng.Uniform());
      for (int j = 0; j < horizons.back(); ++j) rewards.push_back(rng.Uniform() < 0.1 ? 1.0 : 0.0);
    }
    const double gamma = c % 5 == 0 ? 1.0 : 0.95 + 0.05 * rng.Uniform();
    const double lambda = c % 7 == 0 ? 1.0 : 0.8 + 0.2 * rng.Uniform();
    dehp::ChunkSegment s;
    s.chunk_rewards = dehp::ChunkRewards(rewards, horizons, gamma);
    s.horizons = horizons;
    s.values = values;
    s.bootstrap_value = rng.Uniform();
    s.terminated = c % 2 == 0;
    const dehp::GaeResult g = dehp::StepDiscountedGae(s, gamma, lambda);
    double chunk_sum = 0, step_sum = 0;
    int t = 0;
    for (int k = 0; k < chunks; ++k) {
      chunk_sum += std::pow(gamma, t) * s.chunk_rewards[k];
      t += horizons[k];
    }
    for (size_t u = 0; u < rewards.size(); ++u) step_sum += std::pow(gamma, u) * rewards[u];
    gae.push_back(absl::StrCat(
        "{\"gamma\": ", absl::StrFormat("%.17g", gamma),
        ", \"lambda\": ", absl::StrFormat("%.17g", lambda), ", \"step_rewards\": ", List(rewards),
        ", \"horizons\": ", List(horizons), ", \"values\": ", List(values),
        ", \"bootstrap\": ", absl::StrFormat("%.17g", s.bootstrap_value),
        ", \"terminated\": ", s.terminated ? "true" : "false",
        ", \"cpp\": {\"chunk_rewards\": ", List(s.chunk_rewards), ", \"deltas\": ", List(g.deltas),
        ", \"advantages\": ", List(g.advantages), ", \"returns\": ", List(g.returns),
        ", \"discounted_chunk_sum\": ", absl::StrFormat("%.17g", chunk_sum),
        ", \"discounted_step_sum\": ", absl::StrFormat("%.17g", step_sum), "}}"));
  }
  std::vector<std::string> two_hot;
  for (const auto& [lo, hi, n] : {std::tuple<double, double, int>{0.0, 1.0, 201},
                                  {-1.0, 2.0, 51},
                                  {0.0, 1.0, 2},
                                  {-10.0, 10.0, 7}}) {
    const dehp::ValueSupport support(lo, hi, n);
    std::vector<double> targets = {lo - 1.0, lo, hi, hi + 0.5, support.values()[n / 2]};
    for (int i = 0; i < 20; ++i) targets.push_back(lo - 0.2 + (hi - lo + 0.4) * rng.Uniform());
    std::vector<std::string> rows;
    std::vector<double> p(n);
    for (double y : targets) {
      support.TwoHot(y, p.data());
      rows.push_back(List(p));
    }
    two_hot.push_back(absl::StrCat("{\"v_min\": ", lo, ", \"v_max\": ", hi, ", \"atoms\": ", n,
                                   ", \"targets\": ", List(targets), ", \"cpp\": [",
                                   absl::StrJoin(rows, ", "), "]}"));
  }
  const std::string json =
      absl::StrCat("{\"gae\": [", absl::StrJoin(gae, ",\n"), "],\n\"two_hot\": [",
                   absl::StrJoin(two_hot, ",\n"), "]}\n");
  const absl::Status s = dehp::WriteFileAtomic(argv[1], json);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", std::string(s.message()).c_str());
    return 1;
  }
  return 0;
}
