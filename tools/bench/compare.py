#!/usr/bin/env python3
"""Ratios between two `dehp bench ... --record=FILE` records.

    tools/bench/compare.py A.json B.json [--threshold=0.9]

Prints every figure both records hold, A's value, B's value and B / A, and
flags a ratio below --threshold (a regression for throughputs) or above
1 / threshold for latencies (unit "ms"). Says when the two records come from
different CPUs, flags or load, since then a ratio measures the machine too.
Exit code 0; 1 if a figure regressed past the threshold.
"""
import argparse
import json
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--threshold", type=float, default=0.9,
                    help="flag B/A below this (throughputs) or above its inverse (ms)")
    args = ap.parse_args()
    a, b = json.load(open(args.a)), json.load(open(args.b))
    for label, r in (("A", a), ("B", b)):
        print(f"{label}: {r.get('git_commit', '?')[:12]}  {r.get('cpu_model', '?')} "
              f"[{' '.join(r.get('cpu_flags', []))}]  load {r.get('load_before', '?')} -> "
              f"{r.get('load_after', '?')}  `{r.get('command', '')}`")
    if a.get("cpu_model") != b.get("cpu_model") or a.get("cpu_flags") != b.get("cpu_flags"):
        print("note: different CPUs or flags: the ratios compare machines as well as code")
    fa = {f["name"]: f for f in a.get("figures", [])}
    fb = {f["name"]: f for f in b.get("figures", [])}
    common = [n for n in fa if n in fb]
    if not common:
        print("no figure in common")
        return 0
    width = max(len(n) for n in common)
    print(f"\n{'figure':<{width}} {'A':>12} {'B':>12} {'B/A':>8}")
    bad = 0
    for n in common:
        va, vb, unit = fa[n]["value"], fb[n]["value"], fa[n]["unit"]
        if va in (None, 0) or vb is None:
            print(f"{n:<{width}} {va!s:>12} {vb!s:>12} {'-':>8}")
            continue
        ratio = vb / va
        worse = ratio > 1 / args.threshold if unit == "ms" else ratio < args.threshold
        bad += worse
        print(f"{n:<{width}} {va:>12.4g} {vb:>12.4g} {ratio:>7.2f}x{'  <- regression' if worse else ''}")
    only = sorted(set(fa) ^ set(fb))
    if only:
        print(f"\n{len(only)} figure(s) in only one record")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
