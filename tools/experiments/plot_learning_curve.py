#!/usr/bin/python3
"""Plots a DEHP run's learning curve (training success and stage progress per
iteration, from the learner's metrics.jsonl) against the fixed horizons and
the trained head of its final comparison (comparison.json from `dehp train`).

usage: plot_learning_curve.py METRICS.jsonl COMPARISON.json OUT.png [--title T]
"""
import argparse
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("metrics")
    ap.add_argument("comparison")
    ap.add_argument("png")
    ap.add_argument("--title", default="")
    a = ap.parse_args()
    by_iter = {}
    with open(a.metrics) as f:
        for line in f:
            if line.strip():
                m = json.loads(line)
                by_iter[m["iteration"]] = m  # a resumed iteration replaces the old row
    its = sorted(by_iter)
    with open(a.comparison) as f:
        comp = json.load(f)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(its, [100 * by_iter[i]["success"] for i in its], label="DEHP training success")
    ax.plot(its, [100 * by_iter[i]["stage_success"] for i in its], "--",
            label="DEHP training stage progress")
    fixed = [r for r in comp["rows"] if r["name"].startswith("fixed")]
    if fixed:
        best = max(fixed, key=lambda r: r["result"]["success_mean"])
        ax.axhline(100 * best["result"]["success_mean"], color="k", ls=":",
                   label=f"best {best['name']} (eval)")
    head = [r for r in comp["rows"] if r["name"] == "DEHP head"]
    if head:
        ax.axhline(100 * head[0]["result"]["success_mean"], color="C3", ls="-.",
                   label="DEHP head (eval)")
    ax.set_xlabel("iteration")
    ax.set_ylabel("success %")
    ax.set_title(a.title + f"  (eval: {comp['episodes']} episodes x {comp['seeds']} seeds)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.png, dpi=120)


if __name__ == "__main__":
    main()
