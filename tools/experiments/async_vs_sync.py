#!/usr/bin/env python3
"""Summary of tools/experiments/async_vs_sync.sh: sync against async at equal env steps.

    async_vs_sync.py DIR

DIR holds metrics_<mode>_s<seed>.jsonl and eval_<mode>_s<seed>.json. For every run: its env
steps and wall time, its training success over the last fifth of the common budget (the
fewest env steps any run reached, so that both modes are compared at equal env steps), and the
trained head's held-out success. Then the mean and std over seeds per mode.
"""
import glob
import json
import os
import re
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_dehp_curve import load, wall_hours  # noqa: E402


def main():
    d = sys.argv[1]
    runs = {}
    for path in sorted(glob.glob(os.path.join(d, "metrics_*_s*.jsonl"))):
        mode, seed = re.match(r".*metrics_(\w+)_s(\d+)\.jsonl$", path).groups()
        rows = load(path)
        if rows:
            runs[(mode, int(seed))] = rows
    if not runs:
        sys.exit(f"no metrics_*_s*.jsonl in {d}")
    budget = min(rows[-1]["env_steps"] for rows in runs.values())
    print(f"common budget: {budget} env steps (the fewest any run reached)")
    print(f"{'mode':6} {'seed':>4} {'env steps':>10} {'wall h':>7} {'train success, last 1/5':>24} "
          f"{'held-out head':>14}")
    per_mode = {}
    for (mode, seed), rows in sorted(runs.items()):
        window = [r["success"] for r in rows
                  if 0.8 * budget <= r["env_steps"] <= budget and r.get("success") is not None]
        train = statistics.mean(window) if window else float("nan")
        held = float("nan")
        ev = os.path.join(d, f"eval_{mode}_s{seed}.json")
        if os.path.exists(ev):
            table = json.load(open(ev))
            heads = [r for r in table["rows"] if "head" in r["name"].lower()]
            if heads:
                held = heads[-1]["result"]["success_mean"]
        print(f"{mode:6} {seed:>4} {rows[-1]['env_steps']:>10} {wall_hours(rows)[-1]:>7.3f} "
              f"{100 * train:>23.1f}% {100 * held:>13.1f}%")
        per_mode.setdefault(mode, []).append((train, held, wall_hours(rows)[-1]))
    print("mean +- std over training seeds:")
    for mode, v in per_mode.items():
        def ms(xs):
            xs = [x for x in xs if x == x]
            if not xs:
                return "n/a"
            sd = statistics.stdev(xs) if len(xs) > 1 else 0.0
            return f"{100 * statistics.mean(xs):.1f} +- {100 * sd:.1f}%"
        print(f"  {mode:6} train {ms([x[0] for x in v])}, held-out head {ms([x[1] for x in v])}, "
              f"wall {statistics.mean([x[2] for x in v]):.3f} h per run ({len(v)} runs)")


if __name__ == "__main__":
    main()
