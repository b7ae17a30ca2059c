#!/usr/bin/env bash
# Starts (or finds already running) the experiment queue of results/PLAN.md on this
# machine, whatever state the machine is in: one command at the start of a session.
#
#   tools/experiments/session.sh [--dry-run] [--no-start] [--ends-in=MINUTES]
#
#   --dry-run          say what would be done, do nothing
#   --no-start         make sure of the binary (steps 1-3) but do not start the queue
#   --ends-in=MINUTES  this machine's session (and every background job with it) ends
#                      in MINUTES: the queue gets DEADLINE, and defers the steps whose
#                      state could not be carried over past it (queue.sh, system_study.sh)
#
# 1. Turns the kernel's autogroup scheduling off when it can (root), so that `nice`
#    orders the queue against builds and tests (results/PLAN.md, "Carrying runs").
# 2. Installs what is missing with tools/setup.sh (a no-op when all is installed).
# 3. The experiment binary: BIN (default /tmp/exp2) must hold dehp, dehp-learner and
#    dehp-actor from one build. When any is missing (a reset machine), builds the three
#    into BUILD (default build-exp/, apart from build/, so that a rebuild of build/ never
#    changes a running experiment) from the checkout's HEAD, which must then have no
#    uncommitted C++ changes, and copies them there with a REV file naming the commit.
#    A binary already there is kept as it is, whatever HEAD is now: runs resumed across
#    sessions keep one binary. To change it on purpose, remove BIN first.
# 4. Starts tools/experiments/queue.sh in the background (setsid, nohup, nice 5), its
#    log in LOGDIR/queue.log (default /tmp), unless a queue is already running.
# env: BIN, BUILD, LOGDIR (the queue's logs and its lock, queue.lock), NICE (default 5),
#      AUTOGROUP (the sysctl file, default /proc/sys/kernel/sched_autogroup_enabled).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
dry=0 start=1 ends_in=
for a in "$@"; do
  case $a in
    --ends-in=*) ends_in=${a#--ends-in=}
      [[ $ends_in =~ ^[0-9]+$ ]] || { echo "session.sh: --ends-in takes whole minutes, got '$ends_in'" >&2; exit 2; } ;;
    --dry-run) dry=1 ;;
    --no-start) start=0 ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "session.sh: unknown argument '$a' (--dry-run, --no-start, --ends-in=MINUTES, --help)" >&2; exit 2 ;;
  esac
done
bin=${BIN:-/tmp/exp2}
build=${BUILD:-build-exp}
logdir=${LOGDIR:-/tmp}
niceness=${NICE:-5}
[[ $niceness =~ ^[0-9]+$ ]] || { echo "session.sh: NICE must be 0-19" >&2; exit 2; }
say() { echo "session: $*"; }
do_() { if ((dry)); then say "would run: $*"; else "$@"; fi; }

# 1
ag=${AUTOGROUP:-/proc/sys/kernel/sched_autogroup_enabled}
if [[ -r $ag && $(cat "$ag") != 0 ]]; then
  if [[ -w $ag ]]; then
    if ((dry)); then say "would turn autogroup off"; else echo 0 > "$ag"; say "autogroup off"; fi
  else
    say "autogroup is on and cannot be turned off here (not root): nice will not order the queue against other sessions' jobs"
  fi
fi

# 2
if ! tools/setup.sh --check > /dev/null 2>&1; then
  say "packages missing; installing them (tools/setup.sh)"
  do_ tools/setup.sh
fi

# 3
targets=(tools/dehp actor/dehp-actor learner/dehp-learner)
have=1
for t in "${targets[@]}"; do [[ -x $bin/$(basename "$t") ]] || have=0; done
if ((have)); then
  say "binary: $bin ($(cat "$bin/REV" 2> /dev/null || echo 'no REV file'))"
else
  rev=$(git rev-parse --short HEAD)
  if [[ -n $(git status --porcelain -- CMakeLists.txt cmake proto actor learner common tools/CMakeLists.txt \
      tools/dehp 2> /dev/null) ]]; then
    echo "session.sh: $bin lacks a binary and the checkout has uncommitted C++ changes;" \
      "commit or stash them first, so that the experiments' binary is one commit's" >&2
    exit 2
  fi
  say "no binary in $bin: building $rev into $build (about 3 minutes on 2 cores)"
  if ((dry)); then
    say "would run: cmake -S . -B $build -DCMAKE_BUILD_TYPE=Release"
  else
    cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release > /dev/null
  fi
  do_ cmake --build "$build" -j2 --target dehp dehp-actor dehp-learner
  do_ mkdir -p "$bin"
  # through a temporary name: a binary a running process executes cannot be written over
  for t in "${targets[@]}"; do
    b=$(basename "$t")
    do_ cp "$build/$t" "$bin/.$b.tmp"
    do_ mv "$bin/.$b.tmp" "$bin/$b"
  done
  if ((dry)); then say "would write $bin/REV"; else
    echo "main at $rev, built $(date -u +%FT%TZ)" > "$bin/REV"
    say "binary: $bin ($(cat "$bin/REV"))"
  fi
fi

# 4
((start)) || exit 0
# a running queue holds LOGDIR/queue.lock (tools/experiments/queue.sh)
if [[ -e $logdir/queue.lock ]] && ! flock -n "$logdir/queue.lock" true; then
  say "a queue is already running (it holds $logdir/queue.lock); log $logdir/queue.log"
  [[ -z $ends_in ]] ||
    { say "warning: --ends-in does not reach the running queue; it keeps the DEADLINE it started with (if any)"
      say "  LOGDIR=$logdir tools/experiments/queue.sh --stop asks it to stop after its current step (maybe hours;"
      say "  see $logdir/queue.log); once it has stopped, run this again for a queue with the new --ends-in"; }
  exit 0
fi
deadline=()
if [[ -n $ends_in ]]; then
  deadline=(DEADLINE=$(($(date +%s) + ends_in * 60)))
  say "the session ends at $(date -d "@${deadline[0]#DEADLINE=}" +%T): ${deadline[0]}"
fi
if ((dry)); then
  say "would start: ${deadline[*]:+${deadline[*]} }DEHP=$bin/dehp setsid nohup nice -n $niceness tools/experiments/queue.sh > $logdir/queue.log"
  exit 0
fi
env "${deadline[@]}" DEHP=$bin/dehp setsid nohup nice -n "$niceness" tools/experiments/queue.sh > "$logdir/queue.log" 2>&1 < /dev/null &
sleep 2
say "queue started (pid $!), log $logdir/queue.log:"
sed 's/^/  /' "$logdir/queue.log"
