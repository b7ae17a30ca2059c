#!/usr/bin/env bash
# Every experiment still open in results/PLAN.md, one after another, each step
# resumable and skipped once finished: rerun the same command each session.
#
#   tools/experiments/queue.sh [--list] [FIRST_STEP]
#
#   --list      print the steps and each one's command, run nothing
#   FIRST_STEP  start at this step's name (the earlier ones are not run)
#
# Steps, in the order of results/PLAN.md:
#   strategies   issue 14: the training-free strategies, tuned and final
#                (strategies.sh p512x240k; finished cells are skipped)
#   ablations    issue 14: the four DEHP ablations at sigma 0, training run 1
#                (table1_dehp.sh p512x240k 0 1 with ABLATION=...)
#   bimanual     issue 15 item 1 (system_study.sh bimanual_insertion)
#   demo_scale   issue 15 item 3 (demo_scale.sh)
#   leg_low      issue 15 item 2 (system_study.sh leg_assembly_low)
#   leg_med      issue 15 item 2 (system_study.sh leg_assembly_med)
# Not here: the strategies' wall-time pass (strategies_timing.sh), which wants
# the machine to itself.
#
# The queue first copies tools/experiments/ to a private directory and runs
# every script from there, so that editing or checking out the working tree
# while it runs never changes (or kills) a running step. Each step's output
# goes to LOGDIR/queue_<step>.log. A step that fails stops the queue.
#
# Run it in the background, niced, as the results/PLAN.md rows do:
#   DEHP=/tmp/exp2/dehp setsid nohup nice -n 5 tools/experiments/queue.sh > /dev/null 2>&1 &
# env: DEHP (binary, default build/tools/dehp; dehp-learner and dehp-actor beside
#      it), LOGDIR (default /tmp), TMPDIR (where the copy goes, default /tmp).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
steps=(strategies ablations bimanual demo_scale leg_low leg_med)
list=0
first=
for a in "$@"; do
  case $a in
    --list) list=1 ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "queue.sh: unknown flag '$a' (--list, --help)" >&2; exit 2 ;;
    *) first=$a ;;
  esac
done
if [[ -n $first ]] && ! printf '%s\n' "${steps[@]}" | grep -qx -- "$first"; then
  echo "queue.sh: no step '$first'; the steps are: ${steps[*]}" >&2
  exit 2
fi
dehp=${DEHP:-build/tools/dehp}
logdir=${LOGDIR:-/tmp}

# Runs (or, with --list, prints) one step's commands; scripts come from $snap.
go() {
  if ((list)); then echo "  ${ABLATION:+ABLATION=$ABLATION }$*"; else "$@"; fi
}
step() {
  case $1 in
    strategies) go "$snap/strategies.sh" p512x240k speed_cut temporal_ensemble similarity entropy queue bid ;;
    ablations)
      local a
      for a in obs_only mse_critic warm_h3 no_warmup; do
        ABLATION=$a go "$snap/table1_dehp.sh" p512x240k 0 1
      done ;;
    bimanual) go "$snap/system_study.sh" bimanual_insertion ;;
    demo_scale) go "$snap/demo_scale.sh" ;;
    leg_low) go "$snap/system_study.sh" leg_assembly_low ;;
    leg_med) go "$snap/system_study.sh" leg_assembly_med ;;
  esac
}

if ((list)); then
  snap=tools/experiments
  for s in "${steps[@]}"; do echo "$s:"; step "$s"; done
  exit 0
fi
[[ -x $dehp ]] || { echo "queue.sh: no dehp binary at '$dehp' (set DEHP)" >&2; exit 2; }
snap=$(mktemp -d "${TMPDIR:-/tmp}/dehp-queue.XXXXXX")
cp tools/experiments/*.sh tools/experiments/*.py "$snap/"
export DEHP=$dehp DEHP_ROOT=$root
echo "[$(date +%T)] queue: scripts of $(git rev-parse --short HEAD 2> /dev/null || echo '?') copied to $snap, binary $dehp"
started=0
[[ -z $first ]] && started=1
for s in "${steps[@]}"; do
  [[ $s == "$first" ]] && started=1
  ((started)) || continue
  log=$logdir/queue_$s.log
  echo "[$(date +%T)] queue: $s -> $log"
  step "$s" >> "$log" 2>&1 || { echo "[$(date +%T)] queue: $s failed (see $log)"; exit 1; }
  echo "[$(date +%T)] queue: $s done"
done
echo "[$(date +%T)] queue: all steps done"
