#!/usr/bin/env python3
"""The horizon-strategy table (issue 14, item 4) on one frozen policy.

    strategies_table.py --sweep SWEEP.csv --strategies FINAL.csv --seed S
                        [--dehp EVAL.json ...] [--blend final_w<W>_s<SIGMA>.json ...]
                        [--timing TIMING.csv] --out DIR

SWEEP.csv is the Table 1 fixed-h sweep (`dehp sweep`): the best fixed h per sigma at first
evaluation seed S. FINAL.csv is tools/experiments/strategies.sh's final_<policy>.csv (one row
per strategy and sigma, tuned knobs in `params`, wall ms per episode). Each EVAL.json is a
`dehp eval --head` result; its directory name says which run it is:
results/multi_insertion_t1/dehp/<policy>_s<sigma>_r<run>[_<ablation>]/eval_<sampled|greedy>.json.
Runs of one (sigma, method) are pooled: mean and standard deviation over training runs (with
one run, over evaluation seeds). Each --blend JSON is DEHP run 1's greedy head evaluated with
`--blend_seams=W` (results/horizon_strategies/blend_seams/): row dehp_greedy_blend_seams.

Writes DIR/table.csv and DIR/table.md: one row per (sigma, strategy), strategy best_fixed, a
strategy name, dehp_sampled / dehp_greedy, or dehp_<ablation>_sampled / _greedy. Per-attempt
stage rates as in Table 1. Columns that a row's source did not measure are left empty. And
DIR/pareto.png: success against denoiser calls per episode, one panel per sigma, with the
Pareto front (no other row has more success for fewer calls).
"""
import argparse
import csv
import json
import os
import re
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from table1 import attempts  # noqa: E402  (one definition of the per-attempt rates)
from best_cell import rank  # noqa: E402  (one rule for the best fixed h)

# The columns, in its order (training runs and mean h are in table.md).
COLUMNS = ["sigma", "strategy", "params", "episodes", "eval_seeds", "success_mean", "success_std",
           "stage1_attempt", "stage2_attempt", "stage3_attempt", "calls_per_episode",
           "ms_per_episode"]


def sweep_rows(path, seed, key):
    """Rows of a dehp sweep CSV at this first seed, as table rows keyed by `key`."""
    out = []
    with open(path) as f:
        for r in csv.DictReader(f):
            if int(r["seed"]) != seed:
                continue
            seeds = int(r["seeds"])
            stages = [float(r[c]) for c in sorted(k for k in r if re.fullmatch(r"stage\d+_mean", k))]
            row = {
                "sigma": f"{float(r['noise']):g}", "method": key(r),
                "params": r.get("params", f"h={r.get('h', '')}"),
                "episodes": int(r["episodes"]) * seeds, "eval_seeds": f"{seed}-{seed + seeds - 1}",
                "train_runs": 0, "success_mean": float(r["success_mean"]),
                "success_std": float(r["success_std"]),
                "mean_executed_h": float(r["mean_executed_h"]),
                "calls_per_episode": float(r["calls_per_episode"]),
                "ms_per_episode": float(r["ms_per_episode"]) if r.get("ms_per_episode") else None,
                "rank": rank(r),
            }
            for k, v in enumerate(attempts(stages), 1):
                row[f"stage{k}_attempt"] = v
            out.append(row)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sweep", required=True)
    ap.add_argument("--strategies", help="strategies.sh final CSV (absent: no strategy rows yet)")
    ap.add_argument("--seed", required=True, type=int)
    ap.add_argument("--dehp", nargs="*", default=[])
    ap.add_argument("--blend", nargs="*", default=[],
                    help="`dehp eval --head --greedy --blend_seams=W` results of DEHP run 1, "
                    "named .../final_w<W>_s<sigma>.json: rows dehp_greedy_blend_seams, knobs w=W")
    ap.add_argument("--timing", help="strategies_timing.sh CSV: its ms/episode replaces each row's "
                    "own (one short pass under one load, so the rows compare)")
    ap.add_argument("--sigmas", default="0,0.1",
                    help="the noise levels of the table (default 0,0.1, the issue's); rows at "
                    "others, e.g. the Table 1 sweep's, are left out")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    keep = {f"{float(x):g}" for x in a.sigmas.split(",") if x}

    rows = []
    fixed = sweep_rows(a.sweep, a.seed, lambda r: f"fixed_h{r['h']}")
    if not fixed:
        sys.exit(f"strategies_table.py: no rows with seed {a.seed} in {a.sweep}")
    # best_cell.py's rule (highest success, ties to more stage progress), the one
    # strategies.sh and strategies_timing.sh use to pick the h they run
    by_sigma = {}
    for r in fixed:
        by_sigma.setdefault(r["sigma"], []).append(r)
    for sigma, cells in by_sigma.items():
        best = dict(max(cells, key=lambda c: c["rank"]))
        best["method"] = "best_fixed"
        rows.append(best)
    if a.strategies and os.path.exists(a.strategies):
        rows.extend(sweep_rows(a.strategies, a.seed, lambda r: r["strategy"]))

    groups = {}
    for path in a.dehp:
        if path.endswith(".trace.json"):  # `dehp eval --head` writes these beside the result
            continue
        run_dir = os.path.basename(os.path.dirname(os.path.abspath(path)))
        m = re.fullmatch(r".*_s([0-9.]+)_r(\d+)(?:_(.+))?", run_dir)
        if not m:
            sys.exit(f"strategies_table.py: cannot read the run from directory '{run_dir}'")
        mode = "greedy" if "greedy" in os.path.basename(path) else "sampled"
        method = f"dehp_{m.group(3)}_{mode}" if m.group(3) else f"dehp_{mode}"
        with open(path) as f:
            r = json.load(f)
        groups.setdefault((f"{float(r['action_noise']):g}", method), []).append(r)
    for (sigma, method), runs in groups.items():
        succ = [r["success_mean"] for r in runs]
        stages = [statistics.mean(r["stage_mean"][k] for r in runs)
                  for k in range(len(runs[0]["stage_mean"]))]
        ms = [r["ms_per_episode"] for r in runs if "ms_per_episode" in r]
        row = {
            "sigma": sigma, "method": method, "params": "",
            "episodes": runs[0]["episodes_per_seed"] * runs[0]["num_seeds"],
            "eval_seeds": f"{a.seed}-{a.seed + runs[0]['num_seeds'] - 1}",
            "train_runs": len(runs), "success_mean": statistics.mean(succ),
            "success_std": statistics.stdev(succ) if len(runs) > 1 else runs[0]["success_std"],
            "mean_executed_h": statistics.mean(r["mean_executed_h"] for r in runs),
            "calls_per_episode": statistics.mean(r["calls_per_episode"] for r in runs),
            "ms_per_episode": statistics.mean(ms) if len(ms) == len(runs) else None,
        }
        for k, v in enumerate(attempts(stages), 1):
            row[f"stage{k}_attempt"] = v
        rows.append(row)
    for path in a.blend:
        m = re.fullmatch(r"final_w([0-9.]+)_s([0-9.]+)\.json", os.path.basename(path))
        if not m:
            sys.exit(f"strategies_table.py: --blend: cannot read W and sigma from '{path}' "
                     "(final_w<W>_s<sigma>.json)")
        with open(path) as f:
            r = json.load(f)
        if f"{float(r['action_noise']):g}" != f"{float(m.group(2)):g}":
            sys.exit(f"strategies_table.py: {path} holds sigma {r['action_noise']}, not its name's")
        if "blend_seams" not in r or float(r["blend_seams"]) != float(m.group(1)):
            sys.exit(f"strategies_table.py: {path} was not run with --blend_seams={m.group(1)} "
                     f"(its blend_seams: {r.get('blend_seams', 'none')})")
        row = {
            "sigma": f"{float(r['action_noise']):g}", "method": "dehp_greedy_blend_seams",
            "params": f"w={float(m.group(1)):g}",
            "episodes": r["episodes_per_seed"] * r["num_seeds"],
            "eval_seeds": f"{a.seed}-{a.seed + r['num_seeds'] - 1}", "train_runs": 1,
            "success_mean": r["success_mean"], "success_std": r["success_std"],
            "mean_executed_h": r["mean_executed_h"], "calls_per_episode": r["calls_per_episode"],
            "ms_per_episode": r.get("ms_per_episode"),
        }
        for k, v in enumerate(attempts(r["stage_mean"]), 1):
            row[f"stage{k}_attempt"] = v
        rows.append(row)
    rows = [r for r in rows if r["sigma"] in keep]
    if not rows:
        sys.exit(f"strategies_table.py: no rows at sigma {a.sigmas}")
    rows.sort(key=lambda r: (float(r["sigma"]), r["method"] != "best_fixed",
                             -r["success_mean"]))
    timed = None
    rounds = 1
    if a.timing:
        timed = {}
        with open(a.timing) as f:
            for t in csv.DictReader(f):
                timed[(f"{float(t['sigma']):g}", t["strategy"], t["params"])] = t
        rounds = max((int(t.get("rounds") or 1) for t in timed.values()), default=1)
        for r in rows:
            t = timed.get((r["sigma"], r["method"], r["params"]))
            if t is None and any(k[:2] == (r["sigma"], r["method"]) for k in timed):
                print(f"strategies_table.py: warning: {a.timing} times {r['method']} at sigma "
                      f"{r['sigma']} with other knobs than '{r['params']}' (rerun "
                      "strategies_timing.sh); its ms/episode is left empty", file=sys.stderr)
            r["ms_per_episode"] = float(t["ms_per_episode"]) if t else None
            # older passes (one round) have no ratio column
            r["ms_ratio"] = float(t["ratio_to_best_fixed"]) if t and t.get("ratio_to_best_fixed") else None

    os.makedirs(a.out, exist_ok=True)
    stage_cols = [c for c in COLUMNS if c.endswith("_attempt")]
    with open(os.path.join(a.out, "table.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            out = dict(r)
            out["strategy"] = r["method"]
            for k in ["success_mean", "success_std"] + stage_cols:
                out[k] = f"{r[k]:.4f}" if k in r else ""
            out["mean_executed_h"] = f"{r['mean_executed_h']:.2f}"
            out["calls_per_episode"] = f"{r['calls_per_episode']:.1f}"
            out["ms_per_episode"] = "" if r["ms_per_episode"] is None else f"{r['ms_per_episode']:.1f}"
            w.writerow(out)
    pct = lambda v: f"{100 * v:.1f}"
    lines = ["| σ | method | knobs | training runs | success | stage 1 | stage 2 given 1 | "
             "stage 3 given 2 | mean h | calls/episode | ms/episode |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        ms = "" if r["ms_per_episode"] is None else f"{r['ms_per_episode']:.1f}"
        if r.get("ms_ratio") is not None:
            ms += f" ({r['ms_ratio']:.2f}x)"
        st = " | ".join(f"{pct(r[c])}%" if c in r else "" for c in stage_cols)
        lines.append(f"| {r['sigma']} | {r['method']} | {r['params']} | {r['train_runs']} | "
                     f"{pct(r['success_mean'])} ± {pct(r['success_std'])}% | {st} | "
                     f"{r['mean_executed_h']:.2f} | {r['calls_per_episode']:.1f} | {ms} |")
    note = (f"\nEvaluation seeds {a.seed}-{a.seed + 2} (1000 episodes each), never used for tuning. ± is "
            "the standard deviation over training runs where there are several, otherwise over the "
            "evaluation seeds. " + (
                (f"ms/episode is wall time per episode from one timing pass ({os.path.basename(a.timing)}: "
                 "every row back to back on one pinned core and one thread, a few episodes each), "
                 "empty where that pass has no row.\n" if rounds == 1 else
                 f"ms/episode is wall time per episode, the median of {rounds} rounds of one timing "
                 f"pass ({os.path.basename(a.timing)}: each round times every row back to back on "
                 "one pinned core and one thread, a few episodes each, so that a drift of the "
                 "shared host's speed spreads over all rows); in brackets, the median over the "
                 "rounds of its time over the best fixed h's in the same round, the figure to "
                 "compare rows by. Empty where that pass has no row.\n") if timed is not None else
                "ms/episode is wall time on the evaluation's threads, empty where the "
                "binary that made the row did not record it.\n"))
    with open(os.path.join(a.out, "table.md"), "w") as f:
        f.write("\n".join(lines) + "\n" + note)
    print("\n".join(lines))
    plot(rows, os.path.join(a.out, "pareto.png"))


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import math
    sigmas = sorted({r["sigma"] for r in rows}, key=float)
    # one colour per method in every panel
    methods = sorted({r["method"] for r in rows})
    cmap = plt.get_cmap("tab20")
    colour = {m: cmap(i % 20) for i, m in enumerate(methods)}
    fig, axes = plt.subplots(1, len(sigmas), figsize=(6 * len(sigmas), 4.5), squeeze=False)
    for ax, sigma in zip(axes[0], sigmas):
        pts = [r for r in rows if r["sigma"] == sigma]
        front = [r for r in pts if not any(o["success_mean"] > r["success_mean"] and
                                           o["calls_per_episode"] <= r["calls_per_episode"]
                                           for o in pts)]
        front.sort(key=lambda r: r["calls_per_episode"])
        placed = []  # (log10 calls, success) of the labels so far
        span = max(100 * r["success_mean"] for r in pts) - min(100 * r["success_mean"] for r in pts)
        for r in sorted(pts, key=lambda r: -r["success_mean"]):
            kind = "o" if r["method"].startswith("dehp") else ("s" if r["method"] == "best_fixed" else "^")
            x, y = r["calls_per_episode"], 100 * r["success_mean"]
            ax.errorbar(x, y, yerr=100 * r["success_std"], fmt=kind, capsize=3,
                        color=colour[r["method"]])
            # a label near another one (points close in calls and success) goes below
            near = sum(1 for lx, ly in placed
                       if abs(lx - math.log10(x)) < 0.25 and abs(ly - y) < max(1.0, 0.06 * span))
            placed.append((math.log10(x), y))
            ax.annotate(r["method"], (x, y), textcoords="offset points", xytext=(4, 4 - 11 * near),
                        fontsize=7)
        ax.plot([r["calls_per_episode"] for r in front], [100 * r["success_mean"] for r in front],
                "k--", lw=1, label="Pareto front")
        ax.set_xscale("log")
        ax.set_xlabel("denoiser calls per episode")
        ax.set_ylabel("success (%)")
        ax.set_title(f"sigma = {sigma}")
        ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    main()
