#!/usr/bin/env python3
"""DEHP learning curves against environment steps and against wall time.

    plot_dehp_curve.py OUT.png METRICS.jsonl [METRICS.jsonl ...] [--best_fixed P] [--title T]
                       [--labels A,A,B,...]

Each METRICS.jsonl is a learner's metrics file (`dehp train`'s run/metrics.jsonl: one JSON
line per iteration with env_steps and time, the wall clock in Unix seconds); several files
are several training runs, drawn one line each. Training success is smoothed over 10
iterations. Wall time counts from each run's first iteration and excludes gaps of more than
10 minutes (a run stopped and resumed in a later session). --best_fixed draws the best
fixed horizon's success (a fraction) as a dotted line. --labels names each file's group (e.g.
sync,sync,async,async): runs of one group share a colour and one legend entry.
"""
import argparse
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def wall_hours(rows):
    """Cumulative wall time in hours at each row, without gaps over 10 minutes."""
    wall, t, prev = [], 0.0, None
    for r in rows:
        now = r.get("time")
        if now is not None and prev is not None and 0 <= now - prev < 600:
            t += now - prev
        prev = now if now is not None else prev
        wall.append(t / 3600)
    return wall


def load(path):
    rows = {}
    for line in open(path):
        if line.strip():
            m = json.loads(line)
            rows[m["iteration"]] = m  # a resumed iteration replaces the old row
    return [rows[k] for k in sorted(rows)]


def smooth(v, k=10):
    out = []
    for i in range(len(v)):
        w = [x for x in v[max(0, i - k + 1):i + 1] if x is not None]
        out.append(sum(w) / len(w) if w else None)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("png")
    ap.add_argument("metrics", nargs="+")
    ap.add_argument("--best_fixed", type=float)
    ap.add_argument("--title", default="")
    ap.add_argument("--labels", default="", help="comma-separated group of each METRICS file")
    a = ap.parse_args()
    groups = a.labels.split(",") if a.labels else []
    if groups and len(groups) != len(a.metrics):
        ap.error(f"--labels names {len(groups)} groups for {len(a.metrics)} metrics files")
    colours, legended = {}, set()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
    for k, path in enumerate(a.metrics):
        rows = load(path)
        if not rows:
            continue
        succ = smooth([100 * r["success"] if r.get("success") is not None else None for r in rows])
        steps = [r["env_steps"] / 1e6 for r in rows]
        wall = wall_hours(rows)
        if groups:
            colour = colours.setdefault(groups[k], f"C{len(colours)}")
            label = None if groups[k] in legended else groups[k]
            legended.add(groups[k])
        else:
            colour = f"C{k}"
            label = f"run {k + 1}" if len(a.metrics) > 1 else "DEHP (training episodes)"
        ax1.plot(steps, succ, color=colour, label=label)
        ax2.plot(wall, succ, color=colour, label=label)
    for ax in (ax1, ax2):
        if a.best_fixed is not None:
            ax.axhline(100 * a.best_fixed, color="k", ls=":", label="best fixed h (evaluation)")
        ax.grid(alpha=0.3)
    ax1.set_xlabel("environment steps (millions)")
    ax2.set_xlabel("wall time (hours, 2 cores)")
    ax1.set_ylabel("training success, % (10-iteration mean)")
    ax1.legend(fontsize=8)
    fig.suptitle(a.title)
    fig.tight_layout()
    fig.savefig(a.png, dpi=120)


if __name__ == "__main__":
    main()
