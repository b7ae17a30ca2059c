#!/usr/bin/env bash
# Carries every unfinished DEHP run of results/multi_insertion_t1/ into the next
# session (results/PLAN.md, "Carrying runs across sessions"). For each
# work/dehp_TAG/ without train.done, it copies into dehp/TAG/carry/:
#   - the newest learner checkpoint that `dehp inspect` reads back whole;
#   - metrics.jsonl, cut to the iterations that checkpoint holds (ckpt-N holds
#     iterations 0..N-1), so that the resumed run appends without repeats;
#   - head.ckpt.
# The old carry/ is replaced only once the new one is complete. table1_dehp.sh
# resumes from carry/ when its work directory is gone. Commit carry/ afterwards;
# the script prints the `git add` line.
#
#   tools/experiments/carry.sh [BASE]     (default results/multi_insertion_t1)
#
# env: DEHP (binary, default build/tools/dehp)
set -euo pipefail
base=${1:-results/multi_insertion_t1}
dehp=${DEHP:-build/tools/dehp}
carried=()
for work in "$base"/work/dehp_*/; do
  [[ -d $work ]] || continue
  work=${work%/}
  tag=${work##*/dehp_}
  [[ -f $work/train.done ]] && continue
  # The newest checkpoint that reads back whole (the learner resumes from the
  # same one; a file cut short by the end of a session is skipped).
  ckpt=
  for c in $(ls -r "$work"/run/ckpt-*.ckpt 2> /dev/null); do
    if "$dehp" inspect "$c" > /dev/null 2>&1; then ckpt=$c; break; fi
    echo "carry: $c does not read back; trying an older one" >&2
  done
  if [[ -z $ckpt ]]; then
    echo "carry: $tag has no readable learner checkpoint; nothing to carry"
    continue
  fi
  n=$(basename "$ckpt" .ckpt)
  n=$((10#${n#ckpt-}))
  carry=$base/dehp/$tag/carry
  rm -rf "$carry.new"
  mkdir -p "$carry.new"
  cp "$ckpt" "$carry.new/"
  /usr/bin/python3 - "$work/run/metrics.jsonl" "$n" "$carry.new/metrics.jsonl" << 'PY'
import json, sys
src, n, dst = sys.argv[1], int(sys.argv[2]), sys.argv[3]
kept = [line for line in open(src) if line.strip() and json.loads(line)["iteration"] < n]
if len(kept) != n:
    sys.exit(f"carry: {src} has {len(kept)} rows below iteration {n}, expected {n}")
open(dst, "w").writelines(kept)
PY
  [[ -f $work/run/head.ckpt ]] && cp "$work/run/head.ckpt" "$carry.new/"
  rm -rf "$carry"
  mv "$carry.new" "$carry"
  echo "carry: $tag at $(basename "$ckpt") (iterations 0..$((n - 1))) -> $carry"
  carried+=("$carry")
done
((${#carried[@]})) && echo "then: git add ${carried[*]}"
exit 0
