#!/usr/bin/env bash
# tools/experiments/session.sh in a fake checkout (a git repo holding only the script
# and a fake tools/setup.sh), always with --dry-run or --no-start and a fake binary
# directory, so that nothing is built, installed or started: it keeps a complete binary
# and names its REV, plans the build of a missing one into build-exp/, refuses to build
# one from uncommitted C++ changes, finds a running queue by its lock, passes
# --ends-in on as the queue's DEADLINE, and refuses unknown flags.
set -euo pipefail
root=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fake=$work/repo
mkdir -p "$fake/tools/experiments" "$fake/actor"
cp "$root/tools/experiments/session.sh" "$fake/tools/experiments/"
printf '#!/bin/sh\necho "setup $*" >> "%s/setup.txt"\nexit 0\n' "$work" > "$fake/tools/setup.sh"
chmod +x "$fake/tools/setup.sh" "$fake/tools/experiments/session.sh"
echo 'int main() {}' > "$fake/actor/a.cc"
git -C "$fake" init -q && git -C "$fake" add -A &&
  git -C "$fake" -c user.name=t -c user.email=t@t commit -qm init
s=$fake/tools/experiments/session.sh
fail() { echo "FAIL: $1" >&2; cat "$work/out.txt" >&2; exit 1; }

# The autogroup switch is a file of the test's own (AUTOGROUP), never the host's.
export AUTOGROUP=$work/autogroup
echo 1 > "$AUTOGROUP"
# A complete binary directory is kept, and its REV named.
bin=$work/bin
mkdir -p "$bin"
for b in dehp dehp-actor dehp-learner; do printf '#!/bin/sh\n' > "$bin/$b"; chmod +x "$bin/$b"; done
echo "main at abc1234" > "$bin/REV"
BIN=$bin LOGDIR=$work "$s" --dry-run --no-start > "$work/out.txt" 2>&1 || fail "--dry-run --no-start"
grep -q "would turn autogroup off" "$work/out.txt" && [[ $(cat "$AUTOGROUP") == 1 ]] || fail "--dry-run and autogroup"
BIN=$bin LOGDIR=$work "$s" --no-start > "$work/out.txt" 2>&1 || fail "--no-start with a complete binary"
grep -q "binary: $bin (main at abc1234)" "$work/out.txt" || fail "the kept binary's REV"
grep -q "autogroup off" "$work/out.txt" && [[ $(cat "$AUTOGROUP") == 0 ]] || fail "autogroup was not turned off"
grep -q "^setup --check" "$work/setup.txt" || fail "setup.sh --check was not asked"
grep -qE "would start|queue started|already running" "$work/out.txt" && fail "--no-start went on to the queue"

# One of the three missing: the build is planned into build-exp/, from HEAD.
rm "$bin/dehp-actor"
BIN=$bin LOGDIR=$work "$s" --dry-run > "$work/out.txt" 2>&1 || fail "--dry-run with a missing binary"
grep -q "building $(git -C "$fake" rev-parse --short HEAD) into build-exp" "$work/out.txt" || fail "the planned build"
grep -q "would run: cmake -S . -B build-exp -DCMAKE_BUILD_TYPE=Release" "$work/out.txt" &&
  grep -q "would run: cmake --build build-exp -j2 --target dehp dehp-actor dehp-learner" "$work/out.txt" &&
  grep -q "would run: mv $bin/.dehp-actor.tmp $bin/dehp-actor" "$work/out.txt" || fail "the build commands"
[[ ! -e $fake/build-exp && ! -e $bin/dehp-actor ]] || fail "--dry-run built something"

# ... but not from uncommitted C++ changes.
echo '// edited' >> "$fake/actor/a.cc"
if BIN=$bin LOGDIR=$work "$s" --dry-run > "$work/out.txt" 2>&1; then fail "a build from uncommitted C++ was planned"; fi
grep -q "uncommitted C++ changes" "$work/out.txt" || fail "the refusal names the cause"
git -C "$fake" checkout -q -- actor/a.cc

# A running queue (it holds LOGDIR/queue.lock) is found and not started twice.
printf '#!/bin/sh\n' > "$bin/dehp-actor" && chmod +x "$bin/dehp-actor"
exec 8> "$work/queue.lock"
flock -n 8
BIN=$bin LOGDIR=$work "$s" --dry-run --ends-in=30 > "$work/out.txt" 2>&1 8>&- || fail "--dry-run with a running queue"
grep -q "a queue is already running (it holds $work/queue.lock)" "$work/out.txt" || fail "the running queue"
grep -q "warning: --ends-in does not reach the running queue" "$work/out.txt" || fail "the --ends-in warning"
grep -q "would start" "$work/out.txt" && fail "a second queue was planned"
exec 8>&-
# Without one, the start is planned, with the DEADLINE of --ends-in.
BIN=$bin LOGDIR=$work NICE=7 "$s" --dry-run > "$work/out.txt" 2>&1 || fail "--dry-run"
grep -q "would start: DEHP=$bin/dehp setsid nohup nice -n 7 tools/experiments/queue.sh > $work/queue.log" \
  "$work/out.txt" || fail "the planned queue start"
BIN=$bin LOGDIR=$work "$s" --dry-run --ends-in=30 > "$work/out.txt" 2>&1 || fail "--ends-in=30"
deadline=$(sed -n 's/.*would start: DEADLINE=\([0-9]*\) DEHP=.*/\1/p' "$work/out.txt")
[[ -n $deadline ]] && ((deadline >= $(date +%s) + 29 * 60 && deadline <= $(date +%s) + 30 * 60)) ||
  fail "the queue's DEADLINE from --ends-in=30"

if "$s" --ends-in=soon > "$work/out.txt" 2>&1; then fail "--ends-in=soon was accepted"; fi
grep -q "whole minutes" "$work/out.txt" || fail "the --ends-in message"
if "$s" --bogus > "$work/out.txt" 2>&1; then fail "an unknown flag was accepted"; fi
grep -q "unknown argument '--bogus'" "$work/out.txt" || fail "the unknown flag's message"
if NICE=x BIN=$bin "$s" --dry-run > "$work/out.txt" 2>&1; then fail "NICE=x was accepted"; fi
"$s" --help | grep -q "Starts (or finds already running)" || fail "--help"
echo "session test passed"
