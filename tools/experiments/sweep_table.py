#!/usr/bin/env python3
"""Prints a `dehp sweep` CSV as the markdown table used in results/README.md.

    tools/experiments/sweep_table.py results/multi_insertion_rack/sweep.csv

Rows are sorted by noise, then h. For tasks with stages (multi_insertion) the
table also gives each stage's completion rate conditioned on the previous one
(stage k given k-1 = stage k mean / stage k-1 mean), which separates "hard to
reach" from "hard to do once reached".
"""
import argparse
import csv
import sys


def pct(x):
    return f"{100.0 * x:.1f}"


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("csv", help="sweep CSV written by `dehp sweep --out`")
    args = parser.parse_args()
    try:
        with open(args.csv, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        sys.exit(f"sweep_table: cannot read {args.csv}: {e.strerror}")
    need = {"h", "noise", "episodes", "seeds", "success_mean", "success_std", "mean_length",
            "calls_per_episode"}
    if not rows or not need <= set(rows[0]):
        sys.exit(f"sweep_table: {args.csv} is not a dehp sweep CSV "
                 f"(needs columns {', '.join(sorted(need))})")
    stages = [k for k in (1, 2, 3) if f"stage{k}_mean" in rows[0]]
    rows.sort(key=lambda r: (float(r["noise"]), int(r["h"])))

    head = ["h", "σ", "episodes x seeds", "success"]
    head += [f"stage {k}" for k in stages]
    head += [f"stage {k} given {k - 1}" for k in stages[1:]]
    head += ["mean length", "base-policy calls/episode"]
    print("| " + " | ".join(head) + " |")
    print("|" + " --- |" * len(head))
    for r in rows:
        cells = [r["h"], r["noise"], f'{r["episodes"]} x {r["seeds"]}',
                 f'{pct(float(r["success_mean"]))} ± {pct(float(r["success_std"]))}%']
        means = [float(r[f"stage{k}_mean"]) for k in stages]
        for k, m in zip(stages, means):
            cells.append(f'{pct(m)} ± {pct(float(r[f"stage{k}_std"]))}%')
        for prev, cur in zip(means, means[1:]):
            cells.append(f"{100.0 * cur / prev:.0f}%" if prev > 0 else "–")
        cells += [f'{float(r["mean_length"]):.1f}', f'{float(r["calls_per_episode"]):.1f}']
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
