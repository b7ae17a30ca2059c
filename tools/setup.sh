#!/usr/bin/env bash
# Installs the Debian 12 packages that DEHP's build, tests and benchmarks need.
# Idempotent: when every package is already installed it only runs dpkg-query
# (well under a second) and touches nothing.
#
#   tools/setup.sh              build + test + benchmark + deploy-test dependencies
#   tools/setup.sh --build-only only what building needs (deploy/Containerfile)
#   tools/setup.sh --check      list what is missing, install nothing (exit 1 if any)
#   tools/setup.sh --fuzz       also clang and libFuzzer for tools/fuzz.sh (opt-in)
#   tools/setup.sh --container  also podman, runc and mmdebstrap for deploy/build_image.sh and
#                               the opt-in container test (DEHP_CONTAINER_TEST=1)
set -euo pipefail

# build: compilers come with the machine; libraries and code generators from Debian.
build_pkgs=(
  build-essential cmake pkg-config
  libeigen3-dev libmujoco-dev libqhull-dev
  libgrpc++-dev libprotobuf-dev protobuf-compiler protobuf-compiler-grpc
  libabsl-dev libgtest-dev libgmock-dev libbenchmark-dev libopenblas-dev libhdf5-dev
  libegl-dev libegl-mesa0
)
# tests and benchmarks: the independent PyTorch reference and OpenBLAS for it;
# gRPC for tools/python/dehp_status.py (its stubs come from protoc and
# grpc_python_plugin above: Debian's python3-grpc-tools bundles a protoc too
# old for proto3 `optional`); openssl makes the mTLS test's certificates;
# clang checks the thread-safety annotations (tests/tools/thread_safety_check.py);
# ffmpeg encodes `dehp eval --video` (EGL/Mesa, under build, renders it headless).
test_pkgs=(
  python3 python3-torch python3-numpy python3-h5py python3-matplotlib libopenblas0-pthread
  python3-yaml python3-grpcio python3-protobuf openssl clang ffmpeg
)
# deploy tests: tests/tools/slurm_test.sh starts its own one-node Slurm cluster
# (the packages' own services are not used; nothing is enabled by this script);
# tests/tools/netns_test.sh puts learner and actors in network namespaces (`ip netns`).
deploy_pkgs=(
  slurm-wlm munge iproute2
)

# the container image (deploy/build_image.sh): podman with runc (crun refuses cgroup v1/v2
# hybrids), mmdebstrap for the base made from the Debian archive.
container_pkgs=(
  podman runc mmdebstrap
)

# fuzzing (tools/fuzz.sh): clang with libFuzzer and the sanitizer runtimes.
fuzz_pkgs=(
  clang libclang-rt-14-dev
)

check_only=0
build_only=0
fuzz=0
container=0
for arg in "$@"; do
  case "$arg" in
    --check) check_only=1 ;;
    --build-only) build_only=1 ;;
    --fuzz) fuzz=1 ;;
    --container) container=1 ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    *) echo "setup.sh: unknown argument '$arg' (try --help)" >&2; exit 2 ;;
  esac
done

wanted=("${build_pkgs[@]}")
((build_only)) || wanted+=("${test_pkgs[@]}" "${deploy_pkgs[@]}")
((fuzz)) && wanted+=("${fuzz_pkgs[@]}")
((container)) && wanted+=("${container_pkgs[@]}")
missing=()
for p in "${wanted[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$p")
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "setup.sh: all packages present"
  exit 0
fi
if [[ $check_only -eq 1 ]]; then
  echo "setup.sh: missing: ${missing[*]}"
  exit 1
fi
if [[ $(id -u) -ne 0 ]]; then
  if command -v sudo >/dev/null 2>&1; then SUDO=sudo; else
    echo "setup.sh: need root to install: ${missing[*]}" >&2; exit 1
  fi
else
  SUDO=
fi
echo "setup.sh: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
echo "setup.sh: done"
