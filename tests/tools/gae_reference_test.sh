#!/usr/bin/env bash
# Chunk rewards, TD residuals, step-discounted GAE, return targets and the
# two-hot projection against tools/reference/gae_check.py (independent,
# literal double sums in float64).
set -euo pipefail
dump=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$dump" "$work/cases.json"
/usr/bin/python3 tools/reference/gae_check.py --cases "$work/cases.json" --tol 1e-9 | tail -3
