#!/usr/bin/env bash
# `cmake --install` gives a usable package: a separate project finds it with
# find_package(dehp), links dehp::common and runs.
set -euo pipefail
build=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" > "$work/install.log"
test -x "$work/prefix/bin/dehp"
# Every header under include/dehp/ (issue 16): no top-level common/, actor/ or learner/.
test -f "$work/prefix/include/dehp/common/diffusion/chunk_sampler.h"
test -f "$work/prefix/include/dehp/common/dataset/demo_file.h"
test -f "$work/prefix/include/dehp/actor/task.h"
[[ $(ls "$work/prefix/include") == dehp ]] || { ls "$work/prefix/include"; exit 1; }
test -f "$work/prefix/include/dehp/v1/policy.pb.h"
test -f "$work/prefix/share/dehp/configs/policy_1024x3.textproto"
src=$(cd "$(dirname "$0")/consumer" && pwd)
cmake -S "$src" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$work/prefix" > "$work/configure.log"
cmake --build "$work/consumer" -j2 > "$work/build.log"
"$work/consumer/consumer" | grep -q "sampled a 1x8 chunk"
"$work/prefix/bin/dehp" help | grep -q "commands:"
echo "install_test: OK"
