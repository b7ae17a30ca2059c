#!/usr/bin/env bash
# Carries every unfinished long run into the next session (results/PLAN.md,
# "Carrying runs across sessions"): work/ is git-ignored and a session's machine
# may be a fresh one, so what is not committed is lost.
#
# DEHP runs, in every experiment directory that has them (results/*/work/dehp_TAG/
# without train.done: Table 1 and its ablations, the demonstration-scale runs,
# bimanual_insertion, leg_assembly), into DIR/dehp/TAG/carry/:
#   - the newest learner checkpoint that `dehp inspect` reads back whole;
#   - metrics.jsonl, cut to the iterations that checkpoint holds (ckpt-N holds
#     iterations 0..N-1), so that the resumed run appends without repeats;
#   - head.ckpt.
# table1_dehp.sh and system_study.sh resume from carry/ when their work directory
# is gone (dehp_restore_carry in dehp_run_lib.sh).
#
# Pretraining runs whose checkpoint, resume state included, is at most 20 MB (the
# commit limit) and that their script has not marked finished (work/NAME.done): the
# demonstration-scale policies (results/multi_insertion_demo_scale/work/
# p512x240k_d<N>.ckpt, 12 MB) and a system study's policy (results/<system>/work/
# policy_<level>.ckpt), into DIR/carry/NAME/: the checkpoint, its loss curve and the
# finished segments' markers (dehp_restore_pretrain in dehp_run_lib.sh). A larger one
# (bimanual's [1024]x3, ~40 MB) is named and left: it restarts if work/ is lost.
#
# An old carry is replaced only once the new one is complete; one that a finished
# run has spent is removed. A run that cannot be carried is named, the others are
# still carried, and the exit status is 1. Commit the carries afterwards; the
# script prints the `git add -A` line (it stages the removals too).
#
#   tools/experiments/carry.sh [DIR ...]     (default every results/*/ with a work/)
#
# env: DEHP (binary, default build/tools/dehp)
set -euo pipefail
dehp=${DEHP:-build/tools/dehp}
# shellcheck source=tools/experiments/dehp_run_lib.sh
source "$(dirname "$0")/dehp_run_lib.sh"
limit=$((20 * 1024 * 1024))
dirs=("$@")
if ((${#dirs[@]} == 0)); then
  for d in results/*/work; do [[ -d $d ]] && dirs+=("${d%/work}"); done
fi
carried=()
spent=()
failed=0

# carry_dehp DIR: every unfinished DEHP run in DIR/work/.
carry_dehp() {
  local base=$1 work tag ckpt c n carry
  for work in "$base"/work/dehp_*/; do
    [[ -d $work ]] || continue
    work=${work%/}
    tag=${work##*/dehp_}
    [[ -f $work/train.done || -f $base/dehp/$tag/train.done ]] && continue
    # The newest checkpoint that reads back whole (the learner resumes from the
    # same one; a file cut short by the end of a session is skipped).
    ckpt=
    for c in $(ls -r "$work"/run/ckpt-*.ckpt 2> /dev/null); do
      if "$dehp" inspect "$c" > /dev/null 2>&1; then ckpt=$c; break; fi
      echo "carry: $c does not read back; trying an older one" >&2
    done
    if [[ -z $ckpt ]]; then
      echo "carry: $base $tag has no readable learner checkpoint; nothing to carry"
      continue
    fi
    n=$(basename "$ckpt" .ckpt)
    n=$((10#${n#ckpt-}))
    carry=$base/dehp/$tag/carry
    rm -rf "$carry.new"
    mkdir -p "$carry.new"
    cp "$ckpt" "$carry.new/"
    if ! /usr/bin/python3 - "$work/run/metrics.jsonl" "$n" "$carry.new/metrics.jsonl" << 'PY'
import json, sys
src, n, dst = sys.argv[1], int(sys.argv[2]), sys.argv[3]
kept = [line for line in open(src) if line.strip() and json.loads(line)["iteration"] < n]
if len(kept) != n:
    sys.exit(f"carry: {src} has {len(kept)} rows below iteration {n}, expected {n}")
open(dst, "w").writelines(kept)
PY
    then
      echo "carry: $base $tag NOT carried (its metrics do not match $(basename "$ckpt")); the old carry, if any, is kept" >&2
      rm -rf "$carry.new"
      failed=1
      continue
    fi
    if [[ -f $work/run/head.ckpt ]]; then cp "$work/run/head.ckpt" "$carry.new/"; fi
    rm -rf "$carry"
    mv "$carry.new" "$carry"
    echo "carry: $tag at $(basename "$ckpt") (iterations 0..$((n - 1))) -> $carry"
    carried+=("$carry")
  done
}

# carry_pretrain DIR NAME: DIR/work/NAME.ckpt (an unfinished pretraining) into
# DIR/carry/NAME/, if it reads back whole and fits the commit limit.
carry_pretrain() {
  local base=$1 name=$2
  local part=$base/work/$name.ckpt carry=$base/carry/$name size
  [[ -f $part ]] || return 0
  if ! "$dehp" inspect "$part" > /dev/null 2>&1; then
    echo "carry: $part does not read back; nothing to carry" >&2
    return 0
  fi
  size=$(stat -c %s "$part")
  if ((size > limit)); then
    echo "carry: $part is $((size / 1024 / 1024)) MB with its resume state, over the 20 MB commit limit: not carried (it restarts if work/ is lost)"
    return 0
  fi
  # The finished segments' markers are listed before the checkpoint is copied: a
  # segment that finishes in between then leaves its marker out (the restored run
  # resumes that segment, already at its end), never a marker without its steps.
  local markers=() m
  for m in "$base/work/$name".*.done; do [[ -f $m ]] && markers+=("$m"); done
  rm -rf "$carry.new"
  mkdir -p "$carry.new"
  cp "$part" "$carry.new/"
  if [[ -f $part.loss.csv ]]; then cp "$part.loss.csv" "$carry.new/"; fi
  if ((${#markers[@]})); then cp "${markers[@]}" "$carry.new/"; fi
  rm -rf "$carry"
  mv "$carry.new" "$carry"
  echo "carry: pretraining $name -> $carry"
  carried+=("$carry")
}

# drop_spent DIR: carries whose run has finished since are removed; their deletion
# is in the printed `git add -A`. A DEHP run is finished with dehp/TAG/train.done; a
# pretraining when marked work/NAME.done, when demo_scale.sh's policy is in Table
# 1's checkpoints/ (written only once finished), or when the system study's frozen
# policy in DIR/checkpoints/ is past the carried step (with SEGMENTS an earlier
# part's frozen policy stands there while a warm restart goes on).
drop_spent() {
  local base=$1 c name fs cs
  for c in "$base"/dehp/*/carry "$base"/carry/*; do
    [[ -d $c ]] || continue
    if [[ $c == */dehp/*/carry ]]; then
      [[ -f ${c%/carry}/train.done ]] || continue
    else
      name=$(basename "$c")
      if [[ ! -f $base/work/$name.done && ! -f results/multi_insertion_t1/checkpoints/$name.ckpt ]]; then
        [[ -f $base/checkpoints/$name.ckpt ]] || continue
        # either policy unreadable (dehp says which): the carry is kept
        fs=$(dehp_train_step "$dehp" "$base/checkpoints/$name.ckpt") &&
          cs=$(dehp_train_step "$dehp" "$c/$name.ckpt") && ((fs > cs)) || continue
      fi
    fi
    rm -rf "$c"
    echo "carry: $c is spent (its run has finished): removed"
    spent+=("$c")
  done
}

for base in "${dirs[@]}"; do
  base=${base%/}
  [[ -d $base/work ]] || { echo "carry: $base has no work/" >&2; continue; }
  shopt -s nullglob
  drop_spent "$base"
  shopt -u nullglob
  carry_dehp "$base"
  shopt -s nullglob
  # pretraining parts: system_study.sh's policy_<level>.ckpt, demo_scale.sh's
  # p512x240k_d<N>.ckpt; each script marks a finished one work/NAME.done
  for part in "$base"/work/policy_*.ckpt "$base"/work/p512x240k_d*.ckpt; do
    name=$(basename "$part" .ckpt)
    [[ $name == *.frozen ]] && continue
    [[ -f $base/work/$name.done ]] || carry_pretrain "$base" "$name"
  done
  shopt -u nullglob
done
staged=("${carried[@]}" "${spent[@]}")
if ((${#staged[@]})); then echo "then: git add -A ${staged[*]}"; fi
exit "$failed"
