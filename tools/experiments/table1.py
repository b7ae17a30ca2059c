#!/usr/bin/env python3
"""Table 1 of the paper (issue 13, item 3) from a fixed-h sweep and DEHP evaluations.

    table1.py --sweep SWEEP.csv --seed S [--dehp EVAL.json ...] --out DIR
              [--hs 1,2,4,...] [--column NAME=VALUE ...] [--name table]

SWEEP.csv is a `dehp sweep` CSV (rows carry h, noise, episodes, seeds, seed, per-stage
completion means); only rows whose first evaluation seed is S are used. Each EVAL.json is a
`dehp eval --head` result (one trained head, one noise level, from its `action_noise`);
a file name containing "greedy" is the argmax head, any other the sampled head. Several
files at one (noise, method) are independent training runs: their mean and standard
deviation over runs are reported (with one run, the spread over evaluation seeds).

Writes DIR/table1.csv (one row per (sigma, method); method fixed_h<N>, best_fixed,
dehp_sampled, dehp_greedy) and DIR/table1.md rendered from it. *_attempt columns are
per-attempt rates: stage k completed given stage k-1 completed (ratio of the completion
means, which is the pooled rate when every seed runs the same number of episodes); there
is one per stage of the task (the sweep's stageK_mean columns).

--hs is the complete sweep (default Table 1's 1,2,3,4,6,8,12,16): a sigma gets its
best_fixed row only once every one of them is swept. Each --column NAME=VALUE adds a
leading column with that value on every row (e.g. randomization=low). --name renames
the outputs (DIR/NAME.csv, DIR/NAME.md; the other systems' tables are "table").
"""
import argparse
import csv
import json
import os
import statistics
import sys

def columns(stages, extra):
    return ([name for name, _ in extra] +
            ["sigma", "method", "h", "episodes", "eval_seeds", "train_runs", "success_mean",
             "success_std"] + [f"stage{k}_attempt" for k in range(1, stages + 1)] +
            ["calls_per_episode"])


def attempts(stage_means):
    out, prev = [], 1.0
    for m in stage_means:
        out.append(m / prev if prev > 0 else 0.0)
        prev = m
    return out


def fmt_sigma(x):
    return f"{float(x):g}"

# h of a complete Table 1 sweep (tools/experiments/table1_sweep.sh).
FULL_SWEEP = {1, 2, 3, 4, 6, 8, 12, 16}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sweep", required=True)
    ap.add_argument("--seed", required=True, type=int, help="first evaluation seed of the final numbers")
    ap.add_argument("--dehp", nargs="*", default=[])
    ap.add_argument("--out", required=True)
    ap.add_argument("--hs", default=",".join(str(h) for h in sorted(FULL_SWEEP)),
                    help="the complete sweep's h, comma-separated")
    ap.add_argument("--column", action="append", default=[], metavar="NAME=VALUE",
                    help="a leading column with this value on every row")
    ap.add_argument("--name", default="table1", help="output file stem")
    a = ap.parse_args()
    try:
        full_sweep = {int(h) for h in a.hs.split(",")}
    except ValueError:
        sys.exit(f"table1.py: --hs must be comma-separated integers, got '{a.hs}'")
    extra = []
    for c in a.column:
        name, eq, value = c.partition("=")
        if not eq or not name:
            sys.exit(f"table1.py: --column wants NAME=VALUE, got '{c}'")
        if name in columns(64, []) or name in (n for n, _ in extra):
            sys.exit(f"table1.py: --column {name} clashes with another column")
        extra.append((name, value))
    with open(a.sweep) as f:
        header = next(csv.reader(f), [])
    stages = sum(1 for k in range(1, 65) if f"stage{k}_mean" in header)
    if stages == 0:
        sys.exit(f"table1.py: {a.sweep} has no stage1_mean column: not a `dehp sweep` CSV")

    rows = []
    by_sigma = {}
    with open(a.sweep) as f:
        for r in csv.DictReader(f):
            if int(r["seed"]) != a.seed:
                continue
            seeds = int(r["seeds"])
            st = [float(r[f"stage{k}_mean"]) for k in range(1, stages + 1)]
            row = {
                "sigma": fmt_sigma(r["noise"]), "method": f"fixed_h{r['h']}", "h": r["h"],
                "episodes": int(r["episodes"]) * seeds,
                "eval_seeds": f"{a.seed}-{a.seed + seeds - 1}", "train_runs": 0,
                "success_mean": float(r["success_mean"]), "success_std": float(r["success_std"]),
                "calls_per_episode": float(r["calls_per_episode"]),
            }
            for k, v in enumerate(attempts(st), 1):
                row[f"stage{k}_attempt"] = v
            by_sigma.setdefault(row["sigma"], []).append(row)
    if not by_sigma:
        sys.exit(f"table1.py: no rows with seed {a.seed} in {a.sweep}")
    for sigma in sorted(by_sigma, key=float):
        cells = sorted(by_sigma[sigma], key=lambda r: int(r["h"]))
        rows.extend(cells)
        # The best fixed h comes from a complete sweep only: a row still being
        # swept gets no best_fixed (it would be the best of the cells so far).
        if {int(r["h"]) for r in cells} >= full_sweep:
            best = dict(max(cells, key=lambda r: r["success_mean"]))
            best["method"] = "best_fixed"
            rows.append(best)
        else:
            print(f"table1.py: sigma {sigma}: {len(cells)} of {len(full_sweep)} h swept; "
                  "no best_fixed row yet", file=sys.stderr)

    groups = {}
    for path in a.dehp:
        with open(path) as f:
            r = json.load(f)
        method = "dehp_greedy" if "greedy" in os.path.basename(path) else "dehp_sampled"
        groups.setdefault((fmt_sigma(r["action_noise"]), method), []).append(r)
    for (sigma, method), runs in sorted(groups.items(), key=lambda kv: (float(kv[0][0]), kv[0][1])):
        succ = [r["success_mean"] for r in runs]
        if len(runs) > 1:
            std = statistics.stdev(succ)
        else:
            std = runs[0]["success_std"]
        if any(len(r["stage_mean"]) != stages for r in runs):
            sys.exit(f"table1.py: a DEHP evaluation at sigma {sigma} has a stage count other than "
                     f"the sweep's {stages}")
        stage = [statistics.mean(r["stage_mean"][k] for r in runs) for k in range(stages)]
        row = {
            "sigma": sigma, "method": method,
            "h": f"{statistics.mean(r['mean_executed_h'] for r in runs):.2f}",
            "episodes": runs[0]["episodes_per_seed"] * runs[0]["num_seeds"],
            "eval_seeds": f"{a.seed}-{a.seed + runs[0]['num_seeds'] - 1}",
            "train_runs": len(runs), "success_mean": statistics.mean(succ), "success_std": std,
            "calls_per_episode": statistics.mean(r["calls_per_episode"] for r in runs),
        }
        for k, v in enumerate(attempts(stage), 1):
            row[f"stage{k}_attempt"] = v
        rows.append(row)

    os.makedirs(a.out, exist_ok=True)
    attempt_keys = [f"stage{k}_attempt" for k in range(1, stages + 1)]
    with open(os.path.join(a.out, f"{a.name}.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns(stages, extra))
        w.writeheader()
        for r in rows:
            out = dict(extra)
            out.update(r)
            for k in ["success_mean", "success_std"] + attempt_keys:
                out[k] = f"{r[k]:.4f}"
            out["calls_per_episode"] = f"{r['calls_per_episode']:.1f}"
            w.writerow(out)
    pct = lambda v: f"{100 * v:.1f}"
    stage_heads = ["stage 1"] + [f"stage {k} given {k - 1}" for k in range(2, stages + 1)]
    heads = ([name for name, _ in extra] + ["σ", "method", "h", "episodes", "eval seeds",
             "training runs", "success"] + stage_heads + ["calls/episode"])
    lines = ["| " + " | ".join(heads) + " |", "|" + " --- |" * len(heads)]
    for r in rows:
        bold = "**" if r["method"] in ("best_fixed", "dehp_sampled", "dehp_greedy") else ""
        cells = [value for _, value in extra] + [
            r["sigma"], f"{bold}{r['method']}{bold}", str(r["h"]), str(r["episodes"]),
            r["eval_seeds"], str(r["train_runs"]),
            f"{pct(r['success_mean'])} ± {pct(r['success_std'])}%"]
        cells += [f"{pct(r[k])}%" for k in attempt_keys]
        cells.append(f"{r['calls_per_episode']:.1f}")
        lines.append("| " + " | ".join(cells) + " |")
    note = ("\n± is the standard deviation over training runs where training runs > 1, otherwise over "
            "the evaluation seeds. Stage columns are per attempt (stage k given stage k−1).\n")
    with open(os.path.join(a.out, f"{a.name}.md"), "w") as f:
        f.write("\n".join(lines) + "\n" + note)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
