# The DEHP training and evaluation steps that table1_dehp.sh and system_study.sh
# share, and the reading of a policy's train step that carry.sh shares too. Source
# it from the repository root after defining `log MESSAGE` (append to the
# experiment's commands.log) and `run COMMAND...` (log, then run).

# dehp_train_step DEHP FILE: prints the training step of a policy file, as
# `dehp inspect` reads it; fails, saying why on stderr, when the file cannot be
# read or names no step. carry.sh and system_study.sh compare policies with it.
dehp_train_step() {
  local out step
  out=$("$1" inspect --policy="$2") || return 1
  step=$(sed -n 's/^train_step: //p' <<< "$out")
  [[ $step =~ ^[0-9]+$ ]] || { echo "$2: dehp inspect shows no train_step" >&2; return 1; }
  echo "$step"
}

# dehp_restore_carry OUT WORK: a DEHP run carried over from an earlier session
# (tools/experiments/carry.sh committed its newest learner checkpoint, metrics and
# head under OUT/carry/) goes back into WORK/run/, from where `dehp train` resumes,
# when WORK has neither a finished run nor a checkpoint of its own (a fresh
# checkout, or a machine that lost work/).
dehp_restore_carry() {
  local out=$1 work=$2
  [[ -f $work/train.done ]] && return 0
  ls "$work"/run/ckpt-*.ckpt > /dev/null 2>&1 && return 0
  ls "$out"/carry/ckpt-*.ckpt > /dev/null 2>&1 || return 0
  mkdir -p "$work/run"
  cp "$out"/carry/ckpt-*.ckpt "$out/carry/metrics.jsonl" "$work/run/"
  if [[ -f $out/carry/head.ckpt ]]; then cp "$out/carry/head.ckpt" "$work/run/"; fi
  log "resuming from the carried-over $(ls "$out"/carry/ckpt-*.ckpt | tail -n 1)"
}

# dehp_restore_pretrain CARRY WORK NAME: a pretraining carried over by carry.sh
# (CARRY/NAME/: the checkpoint with its resume state, the loss curve and the
# finished segments' markers) goes back into WORK when WORK has no NAME.ckpt.
dehp_restore_pretrain() {
  local carry=$1/$3 work=$2 name=$3
  [[ -f $work/$name.ckpt || ! -f $carry/$name.ckpt ]] && return 0
  mkdir -p "$work"
  cp "$carry"/* "$work/"
  log "resuming pretraining from the carried-over $carry/$name.ckpt"
}

# dehp_train LOG COMMAND...: runs a `dehp train` command, its output copied to
# LOG. `dehp train` resumes an unfinished run, returns at once for a finished one,
# and exits 0 when interrupted too, so its last line says which it was: returns
# the command's status if it failed, else 1, having logged why, unless that line
# says the run finished.
dehp_train() {
  local train_log=$1
  shift
  run "$@" | tee "$train_log" || return  # a failed `dehp train` keeps its exit status
  tail -n 1 "$train_log" | grep -Eq "^train: (training done|done)" ||
    { log "training did not finish ($(tail -n 1 "$train_log")); rerun to resume"; return 1; }
}

# dehp_eval_heads DIR HEAD COMMAND...: the sampled, then the greedy head through a
# `dehp eval` command that lacks --head, --greedy and --out. Each writes
# DIR/eval_MODE.partial.json (and its heatmaps), renamed to eval_MODE.* only when
# the evaluation is complete, so a finished mode is skipped on a rerun and an
# interrupted one starts again.
dehp_eval_heads() {
  local dir=$1 head=$2
  shift 2
  local mode f b
  for mode in sampled greedy; do
    [[ -f $dir/eval_$mode.json ]] && continue
    local greedy=()
    [[ $mode == greedy ]] && greedy=(--greedy)
    run "$@" --head="$head" "${greedy[@]}" --out="$dir/eval_$mode.partial.json" |
      tee "$dir/eval_$mode.txt"
    for f in "$dir"/eval_$mode.partial*; do
      b=$(basename "$f")
      mv "$f" "$dir/${b/.partial/}"
    done
    # the printed output names the files it wrote; they have their final names now
    sed -i 's/eval_\([a-z]*\)\.partial/eval_\1/g' "$dir/eval_$mode.txt"
  done
}

# dehp_keep_training RUN_DIR OUT HEAD: a finished run's files that are committed,
# from RUN_DIR (`dehp train --out=X` writes X/run/): metrics.jsonl and the
# in-training evaluations (eval.jsonl, as OUT/train_eval.jsonl) into OUT, the
# head to HEAD (whole or not at all), then OUT/train.done, which tells a checkout
# without work/ that training finished. A carry of the run (OUT/carry/) is spent
# and goes.
dehp_keep_training() {
  local run_dir=$1 out=$2 head=$3
  cp "$run_dir/metrics.jsonl" "$out/metrics.jsonl"
  if [[ -f $run_dir/eval.jsonl ]]; then cp "$run_dir/eval.jsonl" "$out/train_eval.jsonl"; fi
  cp "$run_dir/head.ckpt" "$head.tmp"
  mv "$head.tmp" "$head"
  touch "$out/train.done"
  rm -rf "$out/carry"
}
