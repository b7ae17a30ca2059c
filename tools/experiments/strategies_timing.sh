#!/usr/bin/env bash
# Wall time per episode of every row of the horizon-strategy table (issue 14, item 4),
# measured in one short pass under one load: the final cells of tools/experiments/
# strategies.sh run for hours, at whatever priority and beside whatever else the machine
# was doing, so their own ms/episode figures are not comparable between rows. This pass
# runs each row's method for a few episodes back to back, on one pinned core and one
# thread, and writes results/horizon_strategies/timing_<policy>.csv; strategies_table.py
# --timing puts those figures in the table's ms_per_episode column.
#
#   tools/experiments/strategies_timing.sh [--if-incomplete] POLICY_NAME
#
#   --if-incomplete  do nothing when timing_<policy>.csv already holds every row this pass
#                    would time, each at EPISODES episodes and taken at a 1-minute load
#                    below IDLE_LOAD (1.5); otherwise wait (up to WAIT seconds) for the load to fall
#                    below it and time them all again, since the figures must come from
#                    one pass (tools/experiments/queue.sh runs it so)
#
# Rows: the best fixed h of the Table 1 sweep (best_cell.py at seed 7001) and every (sigma, strategy, params) of
# final_<policy>.csv, at sigma 0 and 0.1, plus the sampled and greedy heads of DEHP run 1 at
# each of those sigma (results/multi_insertion_t1/checkpoints/head_<policy>_s<sigma>_r1.ckpt;
# the DEHP ablations' heads too when they exist), and run 1's greedy head with blended seams
# where results/horizon_strategies/blend_seams/final_w<W>_s<sigma>.json exists. For a fair figure, run it on an otherwise
# idle machine: it records the load average before and after each row and warns when the
# 1-minute load before a row is at or above IDLE_LOAD.
#
# env: DEHP (binary, default build/tools/dehp), EPISODES (per row, default 30), CPU (the
#      core to pin to, default 1), SEED (evaluation seed, default 8001: a timing seed, not one
#      of the final seeds, and no success figure is read from this pass), WAIT (seconds
#      --if-incomplete waits for an idle machine, default 1800; then it times anyway, and
#      the rows taken under load count as missing for the next --if-incomplete),
#      IDLE_LOAD (the 1-minute load average below which the machine counts as idle, 1.5),
#      ROUNDS (default 3: the whole plan is timed this many times, round after round, so that a
#      drift of the shared host's speed spreads over every row instead of one block of rows; each
#      row's ms_per_episode is its median over the rounds, with ms_min and ms_max beside it, and
#      ratio_to_best_fixed is the median over rounds of its time over the best fixed h's time in
#      the same round, the figure to compare rows by).
set -euo pipefail
usage="usage: strategies_timing.sh [--if-incomplete] POLICY_NAME"
if_incomplete=0
name=
for a in "$@"; do
  case $a in
    --if-incomplete) if_incomplete=1 ;;
    -*) echo "strategies_timing.sh: unknown flag '$a'; $usage" >&2; exit 2 ;;
    *) [[ -z $name ]] || { echo "strategies_timing.sh: one policy name only; $usage" >&2; exit 2; }
       name=$a ;;
  esac
done
[[ -n $name ]] || { echo "$usage" >&2; exit 2; }
wait_max=${WAIT:-1800}
rounds=${ROUNDS:-3}
[[ $rounds =~ ^[0-9]+$ && $rounds -ge 1 ]] || { echo "ROUNDS must be a number >= 1" >&2; exit 2; }
idle=${IDLE_LOAD:-1.5}
[[ $wait_max =~ ^[0-9]+$ ]] || { echo "WAIT must be a number of seconds" >&2; exit 2; }
dehp=${DEHP:-build/tools/dehp}
episodes=${EPISODES:-30}
cpu=${CPU:-1}
seed=${SEED:-8001}
[[ $episodes =~ ^[0-9]+$ && $episodes -ge 1 ]] || { echo "EPISODES must be a number >= 1" >&2; exit 2; }
task=configs/multi_insertion_rack_dt4.textproto
policy=results/multi_insertion_t1/checkpoints/$name.ckpt
out=results/horizon_strategies
final=$out/final_$name.csv
sweep=results/multi_insertion_t1/table1_sweep_$name.csv
weak=${WEAK:-results/multi_insertion_t1/checkpoints/p512.ckpt}
[[ -f $policy ]] || { echo "no $policy" >&2; exit 2; }
[[ -f $sweep ]] || { echo "no $sweep (the Table 1 sweep names the best fixed h)" >&2; exit 2; }
csv=$out/timing_$name.csv
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "round,sigma,strategy,params,episodes,threads,ms_per_episode,calls_per_episode,load_before,load_after" > "$tmp/timing.csv"

load1() { cut -d' ' -f1 /proc/loadavg; }
# time_row SIGMA STRATEGY PARAMS -- dehp eval arguments
time_row() {
  local sigma=$1 strategy=$2 params=$3
  shift 4
  local before after
  before=$(load1)
  if awk -v l="$before" -v m="$idle" 'BEGIN { exit !(l >= m) }'; then
    echo "warning: load average $before before $strategy at sigma $sigma: the figure is not from an idle machine" >&2
  fi
  taskset -c "$cpu" "$dehp" eval --task=$task --policy="$policy" --noise="$sigma" \
    --episodes="$episodes" --seeds=1 --seed="$seed" --threads=1 --envs=32 "$@" \
    --out="$tmp/row.json" < /dev/null > "$tmp/row.txt" 2>&1 ||
    { cat "$tmp/row.txt" >&2; echo "strategies_timing.sh: eval failed for $strategy at sigma $sigma" >&2; exit 1; }
  after=$(load1)
  /usr/bin/python3 - "$tmp/row.json" "$round" "$sigma" "$strategy" "$params" "$episodes" "$before" "$after" \
    >> "$tmp/timing.csv" <<'PY'
import json, sys
path, round_, sigma, strategy, params, episodes, before, after = sys.argv[1:]
r = json.load(open(path))
params = '"' + params.replace('"', '""') + '"' if "," in params else params
print(f"{round_},{sigma},{strategy},{params},{episodes},1,{r['ms_per_episode']:.2f},"
      f"{r['calls_per_episode']:.1f},{before},{after}")
PY
  echo "[$(date +%T)] round $round/$rounds: sigma $sigma $strategy ${params:-}: $(tail -n 1 "$tmp/timing.csv" | awk -F, '{print $(NF-3)}') ms/episode"
}

# The plan, one row per line: sigma, strategy, params, then each dehp eval argument, separated
# by '|' (not IFS whitespace, so an empty params field stays a field, and an argument is one
# field whatever it holds; no knob or path holds a '|').
plan=$tmp/plan.tsv
: > "$plan"
for sigma in 0 0.1; do
  # the rule and the seed strategies.sh and strategies_table.py use; through the
  # strategy loop, as every other row
  h=$(/usr/bin/python3 tools/experiments/best_cell.py --seed=7001 "$sweep" "$sigma" h)
  printf '%s|best_fixed|h=%s|--strategy=fixed|--strategy_args=h=%s\n' "$sigma" "$h" "$h" >> "$plan"
  if [[ -f $final ]]; then
    # strategy,params of every final row at this sigma (params may hold commas, so csv)
    /usr/bin/python3 - "$final" "$sigma" > "$tmp/rows.txt" <<'PY'
import csv, sys
for r in csv.DictReader(open(sys.argv[1])):
    if float(r["noise"]) == float(sys.argv[2]):
        print(r["strategy"] + "\t" + r["params"])
PY
    while IFS=$'\t' read -r strategy params; do
      if [[ $strategy == fixed && $params == "h=$h" ]]; then  # the best fixed h's row
        printf '%s|fixed|%s|same-as-best_fixed\n' "$sigma" "$params" >> "$plan"
        continue
      fi
      # the CSV writes knobs space-separated and names BID's weak policy by file name:
      # commas for --strategy_args, and the weak policy's path again
      args=$(echo "$params" | tr ' ' ',' | sed "s|weak=[^,]*|weak=$weak|")
      printf '%s|%s|%s|--strategy=%s|--strategy_args=%s\n' "$sigma" "$strategy" "$params" \
        "$strategy" "$args" >> "$plan"
    done < "$tmp/rows.txt"
  fi
  shopt -s nullglob
  for head in results/multi_insertion_t1/checkpoints/head_${name}_s${sigma}_r1.ckpt \
      results/multi_insertion_t1/checkpoints/head_${name}_s${sigma}_r1_*.ckpt; do
    [[ -f $head ]] || continue  # no run 1 at this sigma (yet)
    tag=$(basename "$head" .ckpt)
    ablation=${tag#head_${name}_s${sigma}_r1}
    ablation=${ablation#_}
    method=dehp${ablation:+_$ablation}
    printf '%s|%s_sampled||--head=%s\n' "$sigma" "$method" "$head" >> "$plan"
    printf '%s|%s_greedy||--head=%s|--greedy\n' "$sigma" "$method" "$head" >> "$plan"
  done
  # run 1's greedy head with blended seams, where its final cell exists
  head=results/multi_insertion_t1/checkpoints/head_${name}_s${sigma}_r1.ckpt
  for f in "$out"/blend_seams/final_w*_s"$sigma".json; do
    [[ -f $head ]] || { echo "strategies_timing.sh: $f needs $head" >&2; exit 1; }
    w=${f##*/final_w}
    w=$(printf %g "${w%_s"$sigma".json}")  # as strategies_table.py writes it: 0.30 -> 0.3
    printf '%s|dehp_greedy_blend_seams|w=%s|--head=%s|--greedy|--blend_seams=%s\n' "$sigma" "$w" \
      "$head" "$w" >> "$plan"
  done
  shopt -u nullglob
done

# --if-incomplete: every planned (sigma, strategy, params) already has a row in the CSV, at
# this many episodes and rounds, and taken on an idle machine
if ((if_incomplete)) && [[ -f $csv ]] &&
    /usr/bin/python3 - "$csv" "$plan" "$episodes" "$idle" "$rounds" <<'PY'
import csv, sys
have = {(f"{float(r['sigma']):g}", r["strategy"], r["params"]) for r in csv.DictReader(open(sys.argv[1]))
        if int(r["episodes"]) == int(sys.argv[3]) and float(r["load_before"]) < float(sys.argv[4])
        and int(r.get("rounds") or 1) == int(sys.argv[5])}
want = [(f"{float(f[0]):g}", f[1], f[2])
        for f in (l.split("|") for l in open(sys.argv[2]).read().splitlines())]
missing = [w for w in want if w not in have]
for w in missing:
    print(f"strategies_timing.sh: {sys.argv[1]} lacks sigma {w[0]} {w[1]} {w[2]}".rstrip(), file=sys.stderr)
sys.exit(1 if missing else 0)
PY
then
  echo "strategies_timing.sh: $csv already times all $(wc -l < "$plan") rows; nothing to do"
  exit 0
fi
if ((if_incomplete)); then
  # a pass that others share the CPU with measures them too: wait for an idle machine
  waited=0
  while awk -v l="$(load1)" -v m="$idle" 'BEGIN { exit !(l >= m) }' && ((waited < wait_max)); do
    ((waited % 300 == 0)) && echo "[$(date +%T)] strategies_timing.sh: load average $(load1); waiting for it to fall below $idle (up to ${wait_max} s)"
    sleep 30
    waited=$((waited + 30))
  done
fi

for ((round = 1; round <= rounds; round++)); do
  while IFS='|' read -r -a f; do
    sigma=${f[0]} strategy=${f[1]} params=${f[2]}
    if [[ ${f[3]} == same-as-best_fixed ]]; then  # the row just timed
      grep "^$round,$sigma,best_fixed," "$tmp/timing.csv" | sed 's/,best_fixed,/,fixed,/' >> "$tmp/timing.csv"
      continue
    fi
    time_row "$sigma" "$strategy" "$params" -- "${f[@]:3}"
  done < "$plan"
done
# one row per planned row, in the plan's order: the median over the rounds, its range, the
# worst load seen, and the median ratio to the best fixed h of the same sigma and round
/usr/bin/python3 - "$tmp/timing.csv" "$rounds" > "$tmp/summary.csv" <<'PY'
import csv, statistics, sys
raw = list(csv.DictReader(open(sys.argv[1])))
rounds = int(sys.argv[2])
key = lambda r: (r["sigma"], r["strategy"], r["params"])
order, by = [], {}
for r in raw:
    if key(r) not in by:
        order.append(key(r))
    by.setdefault(key(r), {})[r["round"]] = r
w = csv.writer(sys.stdout, lineterminator="\n")
w.writerow(["sigma", "strategy", "params", "episodes", "threads", "ms_per_episode",
            "calls_per_episode", "load_before", "load_after", "rounds", "ms_min", "ms_max",
            "ratio_to_best_fixed"])
best = {k[0]: by[k] for k in order if k[1] == "best_fixed"}  # per sigma, by round
for k in order:
    rs = by[k]
    assert len(rs) == rounds, (k, sorted(rs))
    base = best[k[0]]
    ms = [float(r["ms_per_episode"]) for r in rs.values()]
    ratio = [float(rs[i]["ms_per_episode"]) / float(base[i]["ms_per_episode"]) for i in rs]
    first = rs["1"]
    w.writerow([*k, first["episodes"], first["threads"], f"{statistics.median(ms):.2f}",
                first["calls_per_episode"], max(float(r["load_before"]) for r in rs.values()),
                max(float(r["load_after"]) for r in rs.values()), rounds, f"{min(ms):.2f}",
                f"{max(ms):.2f}", f"{statistics.median(ratio):.3f}"])
PY
mkdir -p "$out"
cp "$tmp/summary.csv" "$csv.tmp"
mv "$csv.tmp" "$csv"
echo "wrote $csv ($(($(wc -l < "$csv") - 1)) rows; $episodes episodes each, the median of $rounds rounds, one thread on core $cpu)"
loaded=$(awk -F, -v m="$idle" 'NR > 1 && $(NF-5) >= m' "$csv" | wc -l)  # load_before
if ((loaded)); then
  echo "warning: $loaded row(s) began at a load average of $idle or more: their figures are not from an idle machine, and --if-incomplete will time the pass again" >&2
fi
