#!/usr/bin/env bash
# Builds the DEHP container image with podman, offline from any registry: a Debian 12
# base made by mmdebstrap from the Debian archive this machine reaches (no docker.io),
# imported into podman, then deploy/Containerfile on top of it.
#
#   deploy/build_image.sh [TAG]        (from the repository root; TAG default localhost/dehp:dev)
#
# env: DEHP_BASE_TAR   where the base tarball is kept (default build-image/debian12-minbase.tar;
#                      reused when present: delete it to refresh the base)
#      DEHP_MIRROR     Debian mirror for mmdebstrap (default: the first URI of this machine's
#                      apt sources, else http://deb.debian.org/debian)
#      DEHP_JOBS       build parallelism inside the image (default: nproc)
#
# Writes build-image/podman_flags: the podman options this host needs to run a container
# (see podman_flags below), one per line, for deploy/ and tests/tools/container_test.sh.
# Needs root, podman and mmdebstrap (tools/setup.sh --container).
set -euo pipefail
tag=${1:-localhost/dehp:dev}
base_tag=localhost/dehp-base:bookworm
out=build-image
tar=${DEHP_BASE_TAR:-$out/debian12-minbase.tar}
[[ $tar == *.tar ]] || { echo "build_image: DEHP_BASE_TAR must end in .tar" >&2; exit 2; }
mkdir -p "$out"
say() { echo "[build_image $(date +%T)] $*"; }
die() { echo "build_image: $*" >&2; exit 1; }
for c in podman mmdebstrap; do
  command -v $c > /dev/null || die "$c is missing: tools/setup.sh --container"
done
[[ -f deploy/Containerfile ]] || die "run from the repository root"

mirror=${DEHP_MIRROR:-}
if [[ -z $mirror ]]; then
  mirror=$(sed -n 's/^URIs: *\([^ ]*\).*/\1/p' /etc/apt/sources.list.d/*.sources 2> /dev/null |
    grep -v security | head -n 1 || true)
  [[ -n $mirror ]] || mirror=http://deb.debian.org/debian
fi

if [[ ! -f $tar || ! -s $tar ]]; then
  rm -rf "$tar"
  say "mmdebstrap: Debian 12 minbase from $mirror -> $tar"
  # the output name must end in .tar: mmdebstrap picks its format from it
  partial=${tar%.tar}.partial.tar
  mmdebstrap --variant=minbase --include=ca-certificates bookworm "$partial" "$mirror" \
    > "$out/mmdebstrap.log" 2>&1 || { tail -n 20 "$out/mmdebstrap.log" >&2; die "mmdebstrap failed"; }
  mv "$partial" "$tar"
fi
say "podman import $tar as $base_tag"
podman import --quiet "$tar" "$base_tag" > /dev/null

# What this host needs to run a container. A plain `podman run` works on most hosts.
# Where it does not, the two failures seen on sandboxed build machines are:
#  - crun refuses a cgroup v1/v2 hybrid ("cgroups in hybrid mode not supported"): runc
#    handles cgroup v1;
#  - no CAP_SYS_RESOURCE, so podman's default rlimits (above the host's) cannot be set:
#    ask for limits at or below the host's own.
podman_flags() {
  if podman run --rm "$base_tag" true > /dev/null 2>&1; then
    return 0
  fi
  local nofile nproc
  nofile=$(ulimit -Hn) nproc=$(ulimit -Hu)
  [[ $nofile == unlimited ]] && nofile=1048576
  [[ $nproc == unlimited ]] && nproc=1048576
  nofile=$((nofile > 65536 ? 65536 : nofile))
  nproc=$((nproc > 65536 ? 65536 : nproc))
  local lim="--ulimit=nofile=$nofile:$nofile --ulimit=nproc=$((nproc / 2)):$((nproc / 2))"
  local global
  for global in "" "--runtime=runc"; do
    # shellcheck disable=SC2086  # word splitting is the point
    if podman $global run $lim --rm "$base_tag" true > /dev/null 2>&1; then
      echo "$global $lim" | tr ' ' '\n'
      return 0
    fi
  done
  podman run --rm "$base_tag" true >&2 || true
  return 1
}
flags_text=$(podman_flags) || die "podman cannot run a container on this host (its error is above)"
printf '%s\n' "$flags_text" | sed '/^$/d' > "$out/podman_flags"
global=() run=()
while read -r f; do
  [[ -z $f ]] && continue
  if [[ $f == --runtime=* ]]; then global+=("$f"); else run+=("$f"); fi
done < "$out/podman_flags"
say "podman flags for this host: ${global[*]:-} ${run[*]:-(none)}"

say "podman build -f deploy/Containerfile -t $tag (base $base_tag)"
start=$(date +%s)
podman "${global[@]}" build "${run[@]}" --build-arg "BASE=$base_tag" \
  --build-arg "JOBS=${DEHP_JOBS:-$(nproc)}" -f deploy/Containerfile -t "$tag" . \
  > "$out/podman_build.log" 2>&1 || { tail -n 30 "$out/podman_build.log" >&2; die "podman build failed (log: $out/podman_build.log)"; }
say "built $tag in $(($(date +%s) - start)) s: $(podman image inspect --format '{{.Size}}' "$tag" | awk '{printf "%.0f MB", $1 / 1e6}')"
podman "${global[@]}" run "${run[@]}" --rm "$tag" learner --help > "$out/learner_help.txt" 2>&1 ||
  die "the image's dehp-learner --help failed: $(tail -n 5 "$out/learner_help.txt")"
say "smoke: dehp-learner --help in the image: ok"
