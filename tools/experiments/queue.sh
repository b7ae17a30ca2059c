#!/usr/bin/env bash
# Every experiment still open in results/PLAN.md, one after another, each step
# resumable and skipped once finished: rerun the same command each session.
#
#   tools/experiments/queue.sh [--list] [FIRST_STEP]
#   tools/experiments/queue.sh --stop
#
#   --list      print the steps and each one's command, run nothing
#   FIRST_STEP  start at this step's name (the earlier ones are not run)
#   --stop      ask the running queue to stop once its current step ends (it
#               writes LOGDIR/queue.stop, which the queue reads between steps;
#               a step can take hours, see LOGDIR/queue.log): the way to change
#               the order, the binary or DEADLINE without killing a step. The
#               stopped queue exits 0 with "stopped before STEP"; run it again to
#               go on. A request that no queue read is dropped when one starts.
#
# Steps, in the order of results/PLAN.md:
#   strategies   issue 14: the training-free strategies, tuned and final
#                (strategies.sh p512x240k; finished cells are skipped)
#   ablations    issue 14: the four DEHP ablations at sigma 0, training run 1
#                (table1_dehp.sh p512x240k 0 1 with ABLATION=...)
#   ablations_s01  issue 14: the same four ablations at sigma 0.1 (~1.7 h each)
#   timing       issue 14: the wall-time pass over every row of the strategy table,
#                the ablations at both sigma included (strategies_timing.sh
#                --if-incomplete, nothing else of the queue beside it), then the table
#                with its ms/episode column (strategies.sh --table-only: no cell is run).
#                Issue 14's last ~3.5 h come first (stop 31): it is the issue nearest
#                to closing, and issue 15's runs are ~20 h either way.
#   policies     issue 15: the base policies of bimanual and of both leg_assembly levels
#                (system_study.sh with POLICY_ONLY=1), whose resume state cannot be
#                carried over a session's end: each one only when it fits before
#                DEADLINE, else deferred to the next queue run (early in the queue, so
#                that it meets a session's start, where the time is)
#   bimanual     issue 15 item 1 (system_study.sh bimanual_insertion)
#   leg_low      issue 15 item 2 (system_study.sh leg_assembly_low)
#   leg_med      issue 15 item 2 (system_study.sh leg_assembly_med)
#   bimanual_runs  issue 15 item 1: DEHP training runs 2 and 3 on bimanual, for the
#                variance over training runs (system_study.sh bimanual_insertion 2, 3;
#                ~2.7 h each; the table gathers every run)
#   leg_low_runs issue 15 item 2: DEHP training runs 2 and 3 at leg_assembly's low
#                level (system_study.sh leg_assembly_low 2, 3; ~2.4 h of training and
#                ~0.4 h of evaluations each). Run 1 missed the +15 asked by 0.5 points
#                (stop 35), so the spread over runs decides it.
#   demo_scale   issue 15 item 3 (demo_scale.sh)
# The queue first copies the step scripts (tools/experiments/*.sh) to a private
# directory and runs them from there, so that editing or checking out the working
# tree while it runs never changes (or kills) a running bash script; bash reads a
# script as it goes, python reads its whole file at start. The python helpers
# (tools/experiments/*.py) and configs/ are read from the working tree when a step
# calls them. Each step's output goes to LOGDIR/queue_<step>.log. A step that
# fails (any one of its runs) stops the queue with that step's status; one that
# exits 75 is deferred (it would not finish before DEADLINE) and the queue goes on.
#
# Run it in the background, niced, as the results/PLAN.md rows do:
#   DEHP=/tmp/exp2/dehp setsid nohup nice -n 5 tools/experiments/queue.sh > /dev/null 2>&1 &
# env: DEHP (binary, default build/tools/dehp; dehp-learner and dehp-actor beside
#      it), LOGDIR (default /tmp), TMPDIR (where the copy goes, default /tmp), THREADS
#      (the steps' threads, default 2), DEADLINE (seconds since the epoch when this
#      machine's session ends, unset: none; tools/experiments/session.sh --ends-in sets
#      it). The steps' other knobs (their tests' toy sizes: OUT, HS, EPISODES, STEPS,
#      ...) are unset: a queue runs the real experiments.
set -euo pipefail

steps=(strategies ablations ablations_s01 timing policies bimanual leg_low leg_med bimanual_runs leg_low_runs demo_scale)
strategies=(speed_cut temporal_ensemble similarity entropy queue bid)

# Runs (or, with --list, prints) one command of a step.
go() {
  if ((list)); then echo "  ${ABLATION:+ABLATION=$ABLATION }${POLICY_ONLY:+POLICY_ONLY=$POLICY_ONLY }$*"; else "$@"; fi
}

# One function per step, step_NAME, its scripts from $snap; each returns the first
# failure's status. main checks that every name in steps has one before it runs any.
step_strategies() { go "$snap/strategies.sh" p512x240k "${strategies[@]}"; }
# The four DEHP ablations at one sigma, training run 1.
ablation_runs() {
  local a
  for a in obs_only mse_critic warm_h3 no_warmup; do
    ABLATION=$a go "$snap/table1_dehp.sh" p512x240k "$1" 1 || return
  done
}
step_ablations() { ablation_runs 0; }
step_ablations_s01() { ablation_runs 0.1; }
step_timing() {
  go "$snap/strategies_timing.sh" --if-incomplete p512x240k || return
  go "$snap/strategies.sh" --table-only p512x240k
}
# The base policies whose resume state is too big to carry over a session's end
# (system_study.sh, DEADLINE): each is pretrained here, before the studies that
# need it, when it fits before DEADLINE; otherwise it is left for the next queue run
# and the step returns 75 (deferred) once the others have had their turn.
step_policies() {
  local sys rc deferred=0
  for sys in bimanual_insertion leg_assembly_low leg_assembly_med; do
    rc=0
    POLICY_ONLY=1 go "$snap/system_study.sh" "$sys" || rc=$?
    ((rc == 75)) && deferred=1
    ((rc == 0 || rc == 75)) || return "$rc"
  done
  return $((deferred ? 75 : 0))
}
step_bimanual() { go "$snap/system_study.sh" bimanual_insertion; }
step_demo_scale() { ABLATION= go "$snap/demo_scale.sh"; }
step_leg_low() { go "$snap/system_study.sh" leg_assembly_low; }
step_leg_med() { go "$snap/system_study.sh" leg_assembly_med; }
# DEHP training runs 2 and 3 of one system_study.sh system, for the spread over
# training runs; a deferred run 2 (75) returns before run 3 starts.
later_runs() {
  go "$snap/system_study.sh" "$1" 2 || return
  go "$snap/system_study.sh" "$1" 3
}
step_bimanual_runs() { later_runs bimanual_insertion; }
step_leg_low_runs() { later_runs leg_assembly_low; }

# The whole queue is one function, read by bash before it runs: an edit of this
# file while it runs changes nothing.
main() {
  local root
  root=$(cd "$(dirname "$0")/../.." && pwd)
  cd "$root"
  list=0
  local first= a stop=0
  for a in "$@"; do
    case $a in
      --list) list=1 ;;
      --stop) stop=1 ;;
      -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; return 0 ;;
      -*) echo "queue.sh: unknown flag '$a' (--list, --stop, --help)" >&2; return 2 ;;
      *) first=$a ;;
    esac
  done
  if ((stop)) && [[ $list == 1 || -n $first ]]; then
    echo "queue.sh: --stop takes no other argument (it only asks the running queue to stop)" >&2
    return 2
  fi
  if [[ -n $first ]] && ! printf '%s\n' "${steps[@]}" | grep -qx -- "$first"; then
    echo "queue.sh: no step '$first'; the steps are: ${steps[*]}" >&2
    return 2
  fi
  local s
  for s in "${steps[@]}"; do
    declare -F "step_$s" > /dev/null || { echo "queue.sh: step '$s' has no function step_$s" >&2; return 2; }
  done
  # The steps' smoke-run knobs (toy sizes for their tests): a queue runs the real
  # experiments, whatever the shell it starts from has exported.
  unset OUT BASE T1 HS EPISODES SEEDS STEPS EVAL_EPISODES EVAL_SEEDS TRAIN_CONFIG POLICY_CONFIG \
    SEGMENTS DEMOS PRETRAIN_STEPS COMMIT_LIMIT ABLATION WEAK CPU SEED WAIT IDLE_LOAD POLICY_ONLY
  if ((list)); then
    snap=tools/experiments
    for s in "${steps[@]}"; do echo "$s:"; "step_$s"; done
    return 0
  fi
  local dehp=${DEHP:-build/tools/dehp} logdir=${LOGDIR:-/tmp}
  if ((stop)); then
    if [[ ! -e $logdir/queue.lock ]] || flock -n "$logdir/queue.lock" true; then
      echo "queue.sh: no queue is running (none holds $logdir/queue.lock); nothing to stop" >&2
      return 1
    fi
    touch "$logdir/queue.stop"
    echo "queue.sh: the running queue stops once its current step ends ($logdir/queue.stop)"
    return 0
  fi
  [[ -x $dehp ]] || { echo "queue.sh: no dehp binary at '$dehp' (set DEHP)" >&2; return 2; }
  # One queue per LOGDIR: the lock is held for the queue's life (and by the steps it
  # starts, which inherit it); tools/experiments/session.sh and --stop test it.
  exec 9> "$logdir/queue.lock"
  flock -n 9 || { echo "queue.sh: another queue is running (it holds $logdir/queue.lock)" >&2; return 3; }
  # A request to a queue that has ended; removed only once the lock is ours, so
  # that a refused second queue never drops a request to the running one.
  rm -f "$logdir/queue.stop" || echo "queue.sh: warning: cannot remove $logdir/queue.stop" >&2
  snap=$(mktemp -d "${TMPDIR:-/tmp}/dehp-queue.XXXXXX")
  # (expanded now: main's locals are gone when the trap runs)
  trap "rm -rf $(printf %q "$snap"); rm -f $(printf %q "$logdir/queue.stop")" EXIT
  cp tools/experiments/*.sh "$snap/"
  export DEHP=$dehp DEHP_ROOT=$root
  local rev
  rev=$(git rev-parse --short HEAD 2> /dev/null || echo '?')
  [[ -n $(git status --porcelain -- tools/experiments 2> /dev/null) ]] && rev="$rev with uncommitted changes"
  echo "[$(date +%T)] queue: scripts of $rev copied to $snap, binary $dehp"
  local started=0 log rc deferred=()
  [[ -z $first ]] && started=1
  for s in "${steps[@]}"; do
    [[ $s == "$first" ]] && started=1
    ((started)) || continue
    if [[ -e $logdir/queue.stop ]]; then
      echo "[$(date +%T)] queue: stopped before $s, as asked (queue.sh --stop)${deferred[*]:+; deferred in this run: ${deferred[*]}}; run the queue again to go on"
      return 0
    fi
    log=$logdir/queue_$s.log
    echo "[$(date +%T)] queue: $s -> $log"
    rc=0
    "step_$s" >> "$log" 2>&1 || rc=$?
    if ((rc == 75)); then
      echo "[$(date +%T)] queue: $s deferred: it would not finish before DEADLINE (see $log); the next queue run starts it again"
      deferred+=("$s")
      continue
    fi
    if ((rc != 0)); then
      echo "[$(date +%T)] queue: $s failed with status $rc (see $log)"
      return "$rc"
    fi
    echo "[$(date +%T)] queue: $s done"
  done
  if ((${#deferred[@]})); then
    echo "[$(date +%T)] queue: all steps done but ${#deferred[@]} deferred: ${deferred[*]}"
  else
    echo "[$(date +%T)] queue: all steps done"
  fi
}

main "$@"
exit
