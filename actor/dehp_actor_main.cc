// dehp-actor: one DEHP actor process. Loads the task and the frozen base
// policy, registers with a dehp-learner, and collects chunk transitions with
// the learner's newest head weights in the learner's mode (sync: one
// iteration per head version; async: continuously), streaming them back.
// Exits 0 when the learner reports training done.
#include <unistd.h>

#include <cstdio>
#include <random>
#include <string>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/flags/usage_config.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "actor/client/dehp_actor.h"
#include "actor/client/learner_client.h"
#include "actor/client/security_flags.h"
#include "actor/run_setup.h"
#include "actor/task.h"
#include "common/crc32c.h"
#include "common/dehp/train_config.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/file_io.h"
#include "common/flag_help.h"
#include "common/log.h"
#include "common/text_config.h"
#include "common/thread_pool.h"

ABSL_FLAG(std::string, learner, "localhost:50051", "learner address, host:port");
ABSL_FLAG(std::string, policy, "", "frozen base policy checkpoint (the learner's --policy)");
ABSL_FLAG(std::string, task, "point_insert", "task name or a TaskConfig .textproto file");
ABSL_FLAG(std::string, config, "",
          "optional TrainConfig textproto; if given it must match the learner's run config");
ABSL_FLAG(std::string, actor_id, "", "stable actor name (default: hostname-pid)");
ABSL_FLAG(int, threads, 2, "env and sampler worker threads");
ABSL_FLAG(int, batch_chunks, 256, "chunk transitions per streamed batch");
ABSL_FLAG(int, max_message_mb, 64, "largest gRPC message, MiB");
ABSL_FLAG(double, give_up_seconds, 300, "exit 1 after the learner is unreachable this long");

namespace dehp {
namespace {

absl::Status Run() {
  const std::string policy_path = absl::GetFlag(FLAGS_policy);
  absl::StatusOr<v1::TaskConfig> task_config = actor::ParseTaskArgument(absl::GetFlag(FLAGS_task));
  if (!task_config.ok()) return task_config.status();
  absl::StatusOr<actor::TaskAndPolicy> loaded = actor::LoadTaskAndPolicy(*task_config, policy_path);
  if (!loaded.ok()) return loaded.status();
  const actor::Task& task = *loaded->task;
  const diffusion::DiffusionPolicy& policy = *loaded->policy;

  actor::DehpActorOptions o;
  o.actor_id = absl::GetFlag(FLAGS_actor_id);
  if (o.actor_id.empty()) {
    char host[256] = {0};
    gethostname(host, sizeof(host) - 1);
    o.actor_id = absl::StrCat(host, "-", getpid());
  }
  // A fresh incarnation per process start lets the learner drop what a
  // crashed predecessor of the same actor id half-sent. It grows with the
  // start time (microseconds, 12 random low bits), so a restart has a
  // higher one: with mTLS the learner lets the same identity take over its
  // own live id only with a higher incarnation.
  std::random_device rd;
  o.incarnation = (static_cast<uint64_t>(absl::ToUnixMicros(absl::Now())) << 12) |
                  (static_cast<uint64_t>(rd()) & 0xfff);
  o.base_policy_crc32c = loaded->policy_crc32c;
  o.batch_size = std::max(1, absl::GetFlag(FLAGS_batch_chunks));
  o.give_up_after = absl::Seconds(absl::GetFlag(FLAGS_give_up_seconds));

  absl::StatusOr<actor::LearnerConnection> connection =
      actor::ConnectLearner(absl::GetFlag(FLAGS_learner), absl::GetFlag(FLAGS_max_message_mb),
                            actor::ClientSecurityFromFlags());
  if (!connection.ok()) return connection.status();
  o.token = connection->token;
  if (!absl::GetFlag(FLAGS_config).empty()) {
    // The learner owns the run's config; a differing local copy is a
    // deployment mistake worth stopping for.
    v1::TrainConfig mine;
    absl::Status s = LoadTextConfig(absl::GetFlag(FLAGS_config), &mine);
    if (!s.ok()) return s;
    mine = ResolveTrainConfig(mine);
    o.expected_config = mine;
  }
  ThreadPool pool(std::max(1, absl::GetFlag(FLAGS_threads)));
  actor::DehpActor actor(o, &task, &policy, &pool, connection->channel);
  return actor.Run();
}

}  // namespace
}  // namespace dehp

int main(int argc, char** argv) {
  const std::string help =
      "usage: dehp-actor --learner=host:port --policy=policy.ckpt [--task=point_insert] "
      "[--actor_id=NAME]\n"
      "                  [--threads=T] [--token_file=F] [--tls_ca=CA [--tls_cert=C "
      "--tls_key=K]]\n\n"
      "Runs the envs of one DEHP actor with the frozen base policy and the learner's head,\n"
      "streaming chunk transitions to dehp-learner. Reconnects with backoff when the learner\n"
      "is away and re-sends what it had not acknowledged; heartbeats keep it registered while\n"
      "it collects or waits.";
  if (dehp::MaybePrintHelp(
          argc, argv, help,
          {{"The run", {"learner", "policy", "task", "config", "actor_id", "threads"}},
           {"Security", {"token_file", "tls_ca", "tls_cert", "tls_key", "tls_server_name"}},
           {"Limits", {"batch_chunks", "max_message_mb", "give_up_seconds"}}},
          {"dehp_actor_main", "security_flags"})) {
    return 0;
  }
  absl::SetProgramUsageMessage(help);
  // --help lists this program's own flags (not only those of a file
  // named like the binary, absl's default).
  absl::FlagsUsageConfig usage;
  usage.contains_help_flags = [](absl::string_view file) {
    return absl::StrContains(file, "dehp_actor_main") || absl::StrContains(file, "security_flags");
  };
  usage.contains_helpshort_flags = usage.contains_help_flags;
  absl::SetFlagsUsageConfig(usage);
  absl::ParseCommandLine(argc, argv);
  const absl::Status s = dehp::Run();
  if (!s.ok()) {
    dehp::Log(dehp::LogLevel::kError, "dehp-actor: %s\n", std::string(s.message()).c_str());
    return 1;
  }
  return 0;
}
