#!/usr/bin/env bash
# Measures, on this machine, what deploy/README.md's "Scaling" section needs:
# one actor's env steps/s while it collects, and the learner's chunks/s while
# it learns, in a sync-mode run of N local actors (one thread each).
#
#   deploy/measure_scaling.sh DEHP DEHP_LEARNER DEHP_ACTOR POLICY_CONFIG ACTORS [ITERATIONS]
#   e.g. deploy/measure_scaling.sh build/tools/dehp build/learner/dehp-learner \
#            build/actor/dehp-actor configs/point_insert_policy.textproto 2 8
#
# Sync mode alternates: actors collect one iteration with version v, then
# the learner runs PPO on it while actors wait. Each log line is timestamped,
# so per version v:  collect = last actor "sent ... version v" - learner
# "-> version v";  learn = learner "iteration v -> v+1" - last actor "sent".
# Versions before critic_warmup_iterations (start-up; PPO moves only the
# critic) are left out; medians are reported.
# The base policy gets 100 pretraining steps: its weights do not change the
# cost of sampling it, only the architecture (POLICY_CONFIG) does.
# Run from the repository root.
set -euo pipefail
dehp=$1 learner=$2 actor=$3 policy_config=$4 actors=$5 iterations=${6:-10}
work=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
# prefix every line with a Unix time in seconds
stamp() { while IFS= read -r line; do printf '%s %s\n' "$(date +%s.%N)" "$line"; done; }

"$dehp" collect --task=point_insert --episodes=20 --out="$work/demos.h5" > /dev/null
sed 's/^\( *total_steps:\).*/\1 100/; s/^\( *warmup_steps:\).*/\1 10/' "$policy_config" \
    > "$work/policy.textproto"
"$dehp" pretrain --task=point_insert --config="$work/policy.textproto" --demos="$work/demos.h5" \
    --out="$work/policy.ckpt" --threads=1 > /dev/null 2>&1
sed "s/^iterations: .*/iterations: $iterations/" configs/point_insert_train.textproto \
    > "$work/train.textproto"

"$learner" --host=127.0.0.1 --port=0 --policy="$work/policy.ckpt" --config="$work/train.textproto" \
    --out="$work/run" --actors="$actors" 2>&1 | stamp > "$work/learner.log" &
pids+=($!)
for ((i = 0; i < 100; i++)); do [[ -s $work/run/learner.port ]] && break; sleep 0.1; done
addr=127.0.0.1:$(< "$work/run/learner.port")
for ((i = 0; i < actors; i++)); do
  "$actor" --learner="$addr" --policy="$work/policy.ckpt" --config="$work/train.textproto" \
      --actor_id="a$i" --threads=1 2>&1 | stamp > "$work/actor$i.log" &
  pids+=($!)
done
for p in "${pids[@]}"; do wait "$p"; done
pids=()

/usr/bin/python3 - "$work" "$actors" << 'PY'
import glob, json, re, statistics, sys
work, actors = sys.argv[1], int(sys.argv[2])
train = open(work + "/train.textproto").read()
publish, learned, chunks, sent = {}, {}, {}, {}
for line in open(work + "/learner.log"):
    m = re.match(r"(\S+) .*dehp-learner: iteration (\d+) -> version (\d+): (\d+) chunks", line)
    if m:
        t, it, v, n = float(m[1]), int(m[2]), int(m[3]), int(m[4])
        learned[it], publish[v], chunks[it] = t, t, n
    m = re.match(r"(\S+) .*dehp-learner: .*listening", line)
    if m:
        publish[0] = float(m[1])
for f in glob.glob(work + "/actor*.log"):
    for line in open(f):
        m = re.match(r"(\S+) .*dehp-actor \S+: sent \d+ chunks of version (\d+)", line)
        if m:
            v = int(m[2])
            sent[v] = max(sent.get(v, 0), float(m[1]))
envs = int(re.search(r"^envs: (\d+)", train, re.M)[1])
steps = int(re.search(r"^steps_per_env: (\d+)", train, re.M)[1])
warmup = int(re.search(r"critic_warmup_iterations: (\d+)", train)[1])
# Env steps per iteration as the learner counted them (metrics.jsonl keeps a
# running total): every env runs at least steps_per_env steps and then to its
# episode's end, so envs * steps_per_env undercounts (issue 17, item 4).
env_steps, prev = {}, 0
for line in open(work + "/run/metrics.jsonl"):
    m = json.loads(line)
    env_steps[m["iteration"]] = m["env_steps"] - prev
    prev = m["env_steps"]
vs = [v for v in sorted(learned) if v >= max(1, warmup) and v in sent and v in publish
      and v in env_steps]
collect = [sent[v] - publish[v] for v in vs]
learn = [learned[v] - sent[v] for v in vs]
rate = [chunks[v] / l for v, l in zip(vs, learn)]
total = [learned[v] - publish[v] for v in vs]
per_it = statistics.median(env_steps[v] for v in vs)
print(f"actors {actors}, {envs} envs x >= {steps} steps per actor per iteration: "
      f"{per_it:.0f} env steps per iteration measured, {len(vs)} iterations")
print(f"  collect  median {statistics.median(collect):.3f} s -> "
      f"{per_it / actors / statistics.median(collect):.0f} env steps/s per actor")
print(f"  learn    median {statistics.median(learn):.3f} s for "
      f"{statistics.median(chunks[v] for v in vs):.0f} chunks -> "
      f"{statistics.median(rate):.0f} chunks/s learner "
      f"({statistics.median(chunks[v] / env_steps[v] for v in vs):.3f} chunks per env step)")
print(f"  iteration median {statistics.median(total):.3f} s -> "
      f"{per_it / statistics.median(total):.0f} env steps/s overall")
PY
