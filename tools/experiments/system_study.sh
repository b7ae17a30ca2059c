#!/usr/bin/env bash
# One of the paper's other systems end to end (issue 15 items 1-2), in the Table 1
# protocol: demonstrations, the frozen base policy, the sigma 0 fixed-h sweep at
# 1000 x 3 on the final evaluation seeds (7001-7003), DEHP with the paper's settings
# for that system, the sampled and greedy heads at 1000 x 3 with their heatmaps, and
# the table in Table 1's CSV format.
#
#   tools/experiments/system_study.sh SYSTEM [RUN]
#
#   SYSTEM  bimanual_insertion  configs/bimanual_insertion_tilted.textproto (randomised
#                               meeting pose, 200 steps), 1000 demos, [1024]x3,
#                               h in {1, 2, 3, 4, 6, 8, 12, 16}, gamma 0.983 lambda 0.985
#           leg_assembly_low    configs/leg_assembly_low.textproto, 800 demos, [1024]x7 LN,
#           leg_assembly_med    h in {1, 2, 4, 8, 16, 24, 32}, gamma 0.997 lambda 0.995;
#                               both levels share results/leg_assembly/ and its table
#                               has a randomization column
#   RUN     the DEHP training seed (default 1; the train config's seed is replaced)
#
# Writes results/<system dir>/: commands.log, sweep_<level>.csv, dehp/<tag>/ (metrics,
# evaluations, heatmaps, learning curve), checkpoints/ (the frozen base policy that every
# later step runs on, at half precision when float32 would be over 20 MB, and the
# trained head) and table.csv / table.md (tools/experiments/table1.py);
# work/ (demos, pretraining and DEHP state) is git-ignored. Resumable: every finished
# step is skipped, pretraining and DEHP training continue from their checkpoints, and
# a clone without work/ runs only what the committed files (the frozen policy,
# dehp/<tag>/train.done with the head, the sweep CSV, the evaluations) lack.
#
# Cost on 2 cores (results/PLAN.md rows 14 and 16): bimanual ~10 CPU-hours; each
# leg_assembly level 15-25 (its [1024]x7 policy alone takes ~0.3-0.6 s per step). On a
# cluster the sweep's cells and the levels are independent jobs.
#
# env: DEHP (binary, default build/tools/dehp), PYTHON, THREADS (default 2), and for
#      smoke runs DEMOS, POLICY_CONFIG, PRETRAIN_STEPS (default the policy config's),
#      HS, EPISODES / SEEDS (sweep and evaluations, default 1000 / 3), TRAIN_CONFIG,
#      STEPS (DEHP iterations, default the train config's), COMMIT_LIMIT (bytes above
#      which the frozen policy is kept at half precision, default 20 MiB), OUT (default
#      results/<system dir>), DEHP_ROOT (the repository to run in, default this
#      script's).
#      POLICY_ONLY=1 stops after the frozen base policy (steps 1-2).
#      SEGMENTS: the pretraining's warm restarts past the policy config's total steps
#      (--resume --steps=N for each N in turn, as Table 1's p512 went to 240k); default
#      none for bimanual, 120000,180000 for both leg_assembly levels (60k ->
#      120k took the medium policy's grasp from 3-20% to 27-40% of 30 tuning episodes,
#      stop 29, and the low policy's success at h = 8 from 9.3% to 19.3% of 300, stop
#      30; 180k took it only to 20.3%, stop 31, so 240k is not run). A segment is budgeted
#      PRETRAIN_MINUTES for each policy config's worth of steps it adds. The committed frozen policy is
#      taken as final only when its train_step (dehp inspect) is the last segment's.
#      DEADLINE (seconds since the epoch; unset: none) is when this machine's session
#      ends, and with it every background job and maybe work/. A base policy whose
#      resume state is too big to carry over (bimanual ~40 MB, leg_assembly ~110 MB) is
#      lost when cut off. So the pretraining runs part by part (the config's steps,
#      then each segment), each only when its budget ends before DEADLINE; at the
#      first part that does not fit, the policy so far is exported to checkpoints/ and
#      the script exits with status 75 ("deferred");
#      tools/experiments/queue.sh goes on with its next step and tries this one again in
#      its next run (tools/experiments/session.sh --ends-in sets DEADLINE). The time
#      budgeted is PRETRAIN_MINUTES: default 50 for bimanual and 120 for a leg_assembly
#      level, about 1.5x the estimated ~35 and ~77 min.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
# Paths below are relative to the repository root: DEHP_ROOT when set (a queue
# runs a copy of this script from elsewhere, tools/experiments/queue.sh), else
# the checkout this script is in.
cd "${DEHP_ROOT:-$here/../..}"
system=${1:-}
run=${2:-1}
dehp=${DEHP:-build/tools/dehp}
py=${PYTHON:-/usr/bin/python3}
threads=${THREADS:-2}
column=()
case $system in
  bimanual_insertion)
    task=configs/bimanual_insertion_tilted.textproto
    policy_config=configs/bimanual_insertion_policy.textproto
    train_config=configs/bimanual_insertion_train.textproto
    hs=1,2,3,4,6,8,12,16 demos=1000 dir=results/bimanual_insertion level=tilted
    pretrain_minutes=50 ;;
  leg_assembly_low|leg_assembly_med)
    level=${system#leg_assembly_}
    task=configs/leg_assembly_$level.textproto
    policy_config=configs/leg_assembly_policy.textproto
    train_config=configs/leg_assembly_train.textproto
    hs=1,2,4,8,16,24,32 demos=800 dir=results/leg_assembly
    column=(--column "randomization=$level")
    # warm restarts (stops 29-31): 60k -> 120k doubled both levels' grasp and the low
    # level's success; 120k -> 180k took the low level's grasp from 85% to 92% but its
    # success only from 19.3% to 20.3% (300 tuning episodes, h = 8), so the
    # parts stop at 180k; each 60k-step part is one session's start
    segments=120000,180000
    pretrain_minutes=120 ;;
  *)
    echo "usage: system_study.sh bimanual_insertion|leg_assembly_low|leg_assembly_med [RUN]" >&2
    exit 2 ;;
esac
[[ $run =~ ^[0-9]+$ ]] || { echo "system_study.sh: RUN must be a number, got '$run'" >&2; exit 2; }
pretrain_minutes=${PRETRAIN_MINUTES:-$pretrain_minutes}
segments=${SEGMENTS-${segments:-}}
prev=0
for s in ${segments//,/ }; do
  [[ $s =~ ^[1-9][0-9]*$ ]] && ((s > prev)) ||
    { echo "system_study.sh: SEGMENTS must be increasing step counts like 120000,240000, got '$segments'" >&2; exit 2; }
  prev=$s
done
deadline=${DEADLINE:-}
[[ $pretrain_minutes =~ ^[0-9]+$ ]] || { echo "system_study.sh: PRETRAIN_MINUTES must be a number" >&2; exit 2; }
[[ -z $deadline || $deadline =~ ^[0-9]+$ ]] ||
  { echo "system_study.sh: DEADLINE must be seconds since the epoch (date +%s), got '$deadline'" >&2; exit 2; }
demos=${DEMOS:-$demos}
policy_config=${POLICY_CONFIG:-$policy_config}
train_config=${TRAIN_CONFIG:-$train_config}
hs=${HS:-$hs}
episodes=${EPISODES:-1000}
seeds=${SEEDS:-3}
out=${OUT:-$dir}
work=$out/work
name=policy_$level
mkdir -p "$work" "$out/checkpoints"
log() { echo "[$(date +%T)] $*" | tee -a "$out/commands.log"; }
run() { log "$*"; "$@"; }
# shellcheck source=tools/experiments/dehp_run_lib.sh
source "$here/dehp_run_lib.sh"

# 1-2. Demonstrations and the frozen base policy. The committed frozen policy
# stands on its own: with it present and no pretraining state in work/ (a fresh
# clone, or work/ lost), neither step runs again.
policy=$work/$name.ckpt
frozen=$out/checkpoints/$name.ckpt
sweep=$out/sweep_$level.csv
# The pretraining's parts: the config's own steps (marker $name.base.done), then
# each segment ($name.<steps>.done); $name.done marks the whole pretraining
# finished, as in demo_scale.sh, and tells carry.sh not to carry it.
base_steps=${PRETRAIN_STEPS:-$(sed -n 's/^ *total_steps: *\([0-9][0-9]*\).*/\1/p' "$policy_config" | head -n 1)}
[[ $base_steps =~ ^[1-9][0-9]*$ ]] ||
  { echo "system_study.sh: no total_steps in $policy_config (or PRETRAIN_STEPS is not a step count)" >&2; exit 2; }
[[ -z $segments ]] || ((${segments%%,*} > base_steps)) ||
  { echo "system_study.sh: SEGMENTS must be past the policy config's $base_steps steps, got '$segments'" >&2; exit 2; }
all_marked() {
  local s
  for s in ${segments//,/ }; do [[ -f $work/$name.$s.done ]] || return 1; done
}
# A $name.done left by an earlier SEGMENTS list (or by this script before the base
# part had its own marker) that lacks a segment now asked for: the base part is
# done, the whole is not.
if [[ -f $work/$name.done ]] && ! all_marked; then
  touch "$work/$name.base.done"
  rm "$work/$name.done"
fi
# Parts still to run and their budget: PRETRAIN_MINUTES for the base part, and for
# a segment in proportion to its steps (120k -> 240k twice 60k -> 120k).
# The script runs the parts that fit before DEADLINE, one by one, and defers the
# rest: so a session's start takes one 60k-step part of a leg_assembly policy.
part_minutes() { echo $(((10#$pretrain_minutes * $1 + base_steps - 1) / base_steps)); }
last_steps=; todo=0; first_minutes=; prev=$base_steps
if [[ ! -f $work/$name.done && ! -f $work/$name.base.done ]]; then
  todo=1 first_minutes=$((10#$pretrain_minutes))
fi
for s in ${segments//,/ }; do
  last_steps=$s
  if [[ ! -f $work/$name.done && ! -f $work/$name.$s.done ]]; then
    todo=$((todo + 1))
    first_minutes=${first_minutes:-$(part_minutes $((s - prev)))}
  fi
  prev=$s
done
# fits MINUTES: a part of that budget ends before DEADLINE (or there is none, or
# the pretraining's resume state is carried over, so a cut-off loses nothing).
fits() { [[ -z $deadline || -d $out/carry/$name ]] || (($(date +%s) + $1 * 60 <= deadline)); }
# frozen_steps FILE: its train step; the script stops when it cannot be read.
frozen_steps() { dehp_train_step "$dehp" "$1" || { log "cannot read the train_step of $1 with $dehp inspect" >&2; exit 1; }; }
# export_frozen: work/'s policy into checkpoints/, which everything after the
# pretraining runs on: the frozen policy (no resume state), at half precision when
# its float32 weights are over the 20 MB commit limit (the [1024]x7 leg_assembly
# policy: 30 MB). A deferred warm restart exports its parts so far, to look at.
export_frozen() {
  cp "$policy.loss.csv" "$out/${name}_pretrain_loss.csv" 2> /dev/null || true
  [[ ! -f $frozen || $policy -nt $frozen ]] || ((!frozen_final)) || return 0
  run "$dehp" inspect --policy="$policy" --out="$work/$name.frozen.ckpt" --force > /dev/null
  if (($(stat -c %s "$work/$name.frozen.ckpt") > ${COMMIT_LIMIT:-20 * 1024 * 1024})); then
    run "$dehp" inspect --policy="$policy" --out="$work/$name.frozen.ckpt" --half --force > /dev/null
    log "note: the float32 policy is over 20 MB; the frozen policy keeps its weights at half precision"
  fi
  if [[ -f $frozen ]]; then
    local was now
    was=$(frozen_steps "$frozen")
    now=$(frozen_steps "$work/$name.frozen.ckpt")
    if [[ ${1:-} == partial ]] && ((now <= was)); then
      log "kept $frozen ($was steps): work/'s policy so far has $now"
      return 0
    fi
    [[ $was == "$now" ]] || set_aside "$was"
  fi
  cp "$work/$name.frozen.ckpt" "$frozen.tmp"
  mv "$frozen.tmp" "$frozen"
}
# set_aside STEPS: the sweep and DEHP results of the frozen policy about to be
# replaced (STEPS training steps) get a _policySTEPS suffix, kept as its record:
# table1.py reads every row of the sweep, and a head is trained on one policy. The
# old policy's DEHP training state in work/ becomes work/old_dehp_..., which
# carry.sh (work/dehp_*) does not carry. The old policy itself is named in the log
# by the commit that holds it, or, when no commit holds this file, kept beside them
# as checkpoints/NAME_policySTEPS.ckpt, so the set-aside heads can be evaluated again.
set_aside() {
  local f to moves=() i rev kept=${frozen%.ckpt}_policy$1.ckpt
  rev=$(git log -1 --format=%h -- "$frozen" 2> /dev/null) || rev=
  if [[ -n $rev ]] && git show "$rev:$(git ls-files --full-name -- "$frozen")" 2> /dev/null | cmp -s - "$frozen"; then
    kept=
  else
    [[ ! -e $kept ]] || { log "cannot keep the $1-step policy as $kept: it exists; move it"; exit 1; }
  fi
  for f in "$sweep" "$out"/dehp/"${level}"_s0_r[0-9]* "$out"/checkpoints/head_"${level}"_s0_r[0-9]*.ckpt \
      "$work"/dehp_"${level}"_s0_r[0-9]*; do
    [[ -e $f && ${f##*/} != *_policy* ]] || continue
    case $f in
      "$work"/*.log) to=$work/old_${f##*/}; to=${to%.log}_policy$1.log ;;
      "$work"/*) to=$work/old_${f##*/}_policy$1 ;;
      *.csv | *.ckpt) to=${f%.*}_policy$1.${f##*.} ;;
      *) to=${f}_policy$1 ;;
    esac
    [[ ! -e $to ]] || { log "cannot set $f aside: $to exists; move one of them"; exit 1; }
    moves+=("$f" "$to")
  done
  # every check passed: only now is anything copied or moved
  if [[ -n $kept ]]; then
    cp "$frozen" "$kept"
    log "the $1-step policy being replaced is in no commit: kept as $kept"
  else
    log "the $1-step policy being replaced is $frozen in git at $rev"
  fi
  for ((i = 0; i < ${#moves[@]}; i += 2)); do
    mv "${moves[i]}" "${moves[i + 1]}"
    log "the frozen policy changes (from $1 steps): ${moves[i]} moved to ${moves[i + 1]}"
  done
}
frozen_final=0
if [[ -f $frozen ]]; then
  if [[ -z $last_steps ]]; then frozen_final=1
  else
    fs=$(frozen_steps "$frozen")
    ((fs >= last_steps)) && frozen_final=1
  fi
fi
if ((frozen_final)) && [[ ! -f $policy ]]; then
  log "the frozen policy $frozen is committed and work/ has no pretraining state: demonstrations and pretraining skipped"
elif ((frozen_final && todo > 0)); then
  log "the frozen policy $frozen is committed and final; work/ is behind it ($todo part(s) not marked done): it is kept, and pretraining skipped"
elif ((todo > 0)) && ! fits "$first_minutes"; then
  log "deferred: the demonstrations and pretraining of $name ($todo part(s) left, the next ~$first_minutes min) would end after the session's deadline ($(date -d "@$deadline" +%T)), and their resume state cannot be carried over; run this again early in a session"
  exit 75
else
  # 1. Demonstrations (the scripted expert at action noise 0.05, as for Table 1).
  [[ -f $work/demos_$level.h5 ]] ||
    run "$dehp" collect --task=$task --episodes="$demos" --noise=0.05 --threads="$threads" \
      --out="$work/demos_$level.h5"

  # 2. The frozen base policy (a pretraining carried over by carry.sh, when its
  # resume state is small enough to commit, continues).
  dehp_restore_pretrain "$out/carry" "$work" "$name"
  if [[ ! -f $work/$name.done && ! -f $work/$name.base.done ]]; then
    resume=(--force); [[ -f $policy ]] && resume=(--resume)
    steps=(); [[ -n ${PRETRAIN_STEPS:-} ]] && steps=(--steps="$PRETRAIN_STEPS")
    run "$dehp" pretrain --task=$task --demos="$work/demos_$level.h5" --config="$policy_config" \
      --out="$policy" --threads="$threads" "${steps[@]}" "${resume[@]}"
    touch "$work/$name.base.done"
  fi
  prev=$base_steps
  for s in ${segments//,/ }; do
    from=$prev prev=$s
    [[ -f $work/$name.done || -f $work/$name.$s.done ]] && continue
    minutes=$(part_minutes $((s - from)))
    if ! fits "$minutes"; then
      export_frozen partial
      log "deferred: the warm restart of $name from $from to $s steps (~$minutes min) would end after the session's deadline ($(date -d "@$deadline" +%T)); the parts before it are done, and $frozen has $(frozen_steps "$frozen") steps; run this again early in a session"
      exit 75
    fi
    [[ -f $policy ]] || { log "no $policy to warm-restart to $s steps (work/ lost a part of it): remove $work/$name*.done to pretrain again from scratch"; exit 1; }
    run "$dehp" pretrain --task=$task --demos="$work/demos_$level.h5" --config="$policy_config" \
      --out="$policy" --threads="$threads" --steps="$s" --resume
    touch "$work/$name.$s.done"
  done
  touch "$work/$name.done"
  export_frozen
  if [[ -n $last_steps ]]; then
    fs=$(frozen_steps "$frozen")
    ((fs >= last_steps)) || { log "$frozen has $fs training steps, not the last segment's $last_steps"; exit 1; }
  fi
  rm -rf "$out/carry/$name"  # a carried-over part of it is spent
fi
policy=$frozen
if [[ ${POLICY_ONLY:-} == 1 ]]; then
  log "POLICY_ONLY: the frozen policy $frozen is ready; sweep and DEHP not run"
  exit 0
fi

# 3. The sigma 0 sweep (resumes cell by cell).
run "$dehp" sweep --task=$task --policy="$policy" --hs="$hs" --noises=0 --episodes="$episodes" \
  --seeds="$seeds" --seed=7001 --threads="$threads" --out="$sweep"

# 4. DEHP with the system's paper settings, then its heads on the final seeds.
tag=${level}_s0_r$run
dout=$out/dehp/$tag
dwork=$work/dehp_$tag
mkdir -p "$dout"
cfg=$dout/train.textproto
if [[ ! -f $cfg ]]; then
  sed "s/^seed: .*/seed: $run/" "$train_config" > "$cfg"
  grep -q "^seed: $run\$" "$cfg" || { echo "no seed line in $train_config" >&2; rm -f "$cfg"; exit 2; }
fi
head=$out/checkpoints/head_$tag.ckpt
# $dout/train.done (committed beside the metrics and the head) says that training
# finished: a rerun without work/ goes straight to the evaluations.
if [[ -f $dout/train.done ]]; then
  log "DEHP run $tag finished earlier ($dout/train.done): training skipped"
  [[ -f $head ]] || { log "$dout/train.done is there but $head is not: restore it from git"; exit 1; }
else
  steps=(); [[ -n ${STEPS:-} ]] && steps=(--steps="$STEPS")
  dehp_restore_carry "$dout" "$dwork"  # a run carried over by tools/experiments/carry.sh
  dehp_train "$dwork.log" "$dehp" train --task=$task --noise=0 --policy="$policy" --config="$cfg" \
    --out="$dwork" --actors=2 --actor_threads=1 --compare_hs= "${steps[@]}" || exit
  dehp_keep_training "$dwork/run" "$dout" "$head"
fi
dehp_eval_heads "$dout" "$head" "$dehp" eval --task=$task --noise=0 --policy="$policy" \
  --episodes="$episodes" --seeds="$seeds" --seed=7001 --threads="$threads"
run "$py" tools/experiments/plot_dehp_curve.py "$dout/learning_curve.png" "$dout/metrics.jsonl" \
  --title "$system, sigma 0, run $run"

# 5. The table: this level's rows (every DEHP run of it), then all levels together.
evals=()
for d in "$out"/dehp/${level}_s0_r*; do
  [[ ${d##*/} =~ ^${level}_s0_r[0-9]+$ ]] || continue  # not the runs of an earlier policy
  for f in "$d"/eval_sampled.json "$d"/eval_greedy.json; do [[ -f $f ]] && evals+=("$f"); done
done
run "$py" tools/experiments/table1.py --sweep "$sweep" --seed 7001 --hs "$hs" "${column[@]}" \
  --name "table_$level" --dehp "${evals[@]}" --out "$out"
first=1
for t in "$out"/table_*.csv; do
  if ((first)); then cat "$t"; first=0; else tail -n +2 "$t"; fi
done > "$out/table.csv"
first=1
for t in "$out"/table_*.md; do
  if ((first)); then grep "^|" "$t"; first=0; else grep "^|" "$t" | tail -n +3; fi
done > "$out/table.md"
grep -v "^|" "$t" >> "$out/table.md"  # the footnote
log "done $system run $run: $out/table.csv"
