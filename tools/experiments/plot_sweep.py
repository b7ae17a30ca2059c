#!/usr/bin/python3
"""Plots success vs fixed execution horizon h, one line per action-noise level
(the paper's middle panel), from a `dehp sweep` CSV. Optional DEHP points
(JSON files from `dehp eval --head --out`) are drawn as markers.

usage: plot_sweep.py SWEEP.csv OUT.png [--title T] [--dehp NOISE=FILE.json ...]
                     [--metric success|stage1|stage2|...]
"""
import argparse
import csv
import json
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("csv")
    ap.add_argument("png")
    ap.add_argument("--title", default="")
    ap.add_argument("--dehp", nargs="*", default=[])
    ap.add_argument("--metric", default="success",
                    help="success (default) or stageK: fraction of episodes that completed stage K")
    a = ap.parse_args()
    rows = defaultdict(list)
    counts = set()
    with open(a.csv) as f:
        for r in csv.DictReader(f):
            rows[float(r["noise"])].append(
                (int(r["h"]), 100 * float(r[a.metric + "_mean"]), 100 * float(r[a.metric + "_std"])))
            counts.add((r["episodes"], r["seeds"]))
    fig, ax = plt.subplots(figsize=(6, 4))
    colors = {}
    for noise in sorted(rows):
        pts = sorted(rows[noise])
        line = ax.errorbar([p[0] for p in pts], [p[1] for p in pts], yerr=[p[2] for p in pts],
                           marker="o", capsize=3, label=f"fixed h, σ={noise:g}")
        colors[noise] = line[0].get_color()
    for spec in a.dehp:
        noise, path = spec.split("=", 1)
        r = json.load(open(path))
        c = colors.get(float(noise), "k")
        ax.errorbar([r["mean_executed_h"]], [100 * r["success_mean"]],
                    yerr=[100 * r["success_std"]], marker="*", markersize=14, color=c,
                    linestyle="none", label=f"DEHP, σ={float(noise):g}")
    ax.set_xlabel("execution horizon h (DEHP: mean executed h)")
    ax.set_ylabel("success rate (%)" if a.metric == "success" else f"{a.metric} completed (%)")
    n = ", ".join(f"{e} episodes x {s} seeds" for e, s in sorted(counts))
    ax.set_title((a.title + "\n" if a.title else "") + n, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(a.png, dpi=120)


if __name__ == "__main__":
    main()
