#include "learner/metrics_row.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/metrics_file.h"

namespace dehp {
std::string MetricsJsonLine(const MetricsRow& r) {
  const UpdateStats& st = r.stats;
  std::string line = absl::StrFormat(
      "{\"iteration\": %lld, \"version\": %lld, \"env_steps\": %lld, \"chunks\": %lld, "
      "\"episodes\": %lld, \"success\": %s, \"stage_success\": %s, \"mean_h\": %s, "
      "\"horizon_hist\": [%s], \"policy_loss\": %s, \"value_loss\": %s, \"entropy\": %s, "
      "\"approx_kl\": %s, \"clip_fraction\": %s, \"explained_variance\": %s, "
      "\"head_updated\": %s, \"epochs\": %d, \"skipped_steps\": %d",
      static_cast<long long>(r.iteration), static_cast<long long>(r.version),
      static_cast<long long>(r.env_steps), static_cast<long long>(r.chunks),
      static_cast<long long>(r.episodes), JsonNumber(r.success, 4), JsonNumber(r.stage_success, 4),
      JsonNumber(r.mean_h, 3), absl::StrJoin(r.horizon_hist, ", "), JsonNumber(st.policy_loss, 6),
      JsonNumber(st.value_loss, 6), JsonNumber(st.entropy, 4), JsonNumber(st.approx_kl, 6),
      JsonNumber(st.clip_fraction, 4), JsonNumber(st.explained_variance, 4),
      st.head_updated ? "true" : "false", st.epochs, st.skipped_steps);
  if (!r.actors.empty()) {
    std::vector<std::string> quoted;
    for (const std::string& a : r.actors) quoted.push_back(JsonString(a));
    absl::StrAppendFormat(&line, ", \"actors\": [%s], \"max_lag\": %lld, \"lag_hist\": [%s]",
                          absl::StrJoin(quoted, ", "), static_cast<long long>(r.max_lag),
                          absl::StrJoin(r.lag_hist, ", "));
  }
  if (r.has_eval) {
    for (const auto& [key, e] :
         {std::pair{"eval", &r.eval}, std::pair{"best_eval", &r.best_eval}}) {
      absl::StrAppendFormat(&line,
                            ", \"%s\": {\"version\": %lld, \"episodes\": %lld, \"success\": %s, "
                            "\"stage_success\": %s, \"mean_h\": %s}",
                            key, static_cast<long long>(e->version),
                            static_cast<long long>(e->episodes), JsonNumber(e->success, 4),
                            JsonNumber(e->stage_success, 4), JsonNumber(e->mean_h, 3));
    }
  }
  absl::StrAppendFormat(&line, ", \"seconds\": %.1f, \"time\": %.3f}\n", r.seconds, r.time);
  return line;
}

}  // namespace dehp
