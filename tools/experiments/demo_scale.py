#!/usr/bin/env python3
"""The demonstration-scale table and plot (issue 15 item 3) from per-size Table 1 tables.

    demo_scale.py --out DIR N=TABLE1.csv [N=TABLE1.csv ...]

Each TABLE1.csv is tools/experiments/table1.py's output for the base policy trained on N demos.
Its sigma 0 rows are kept, with a `demos` column first. Writes DIR/table.csv, DIR/table.md and
DIR/success_vs_demos.png (the best fixed h and the DEHP heads against N, ± as in table1.csv).
"""
import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

PLOTTED = [("best_fixed", "best fixed h"), ("dehp_sampled", "DEHP (sampled head)"),
           ("dehp_greedy", "DEHP (greedy head)")]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("tables", nargs="+", help="N=TABLE1.csv")
    a = ap.parse_args()
    rows, columns = [], None
    for item in a.tables:
        n, sep, path = item.partition("=")
        if not sep or not n.isdigit():
            ap.error(f"'{item}' is not N=TABLE1.csv")
        if not os.path.exists(path):
            sys.exit(f"demo_scale.py: {path} does not exist")
        with open(path) as f:
            reader = csv.DictReader(f)
            columns = columns or reader.fieldnames
            for r in reader:
                if float(r["sigma"]) == 0.0:
                    rows.append({"demos": int(n), **r})
    if not rows:
        sys.exit("demo_scale.py: no sigma 0 rows in the tables given")
    rows.sort(key=lambda r: (r["demos"], r["method"]))
    os.makedirs(a.out, exist_ok=True)
    fields = ["demos"] + list(columns)
    with open(os.path.join(a.out, "table.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    shown = [r for r in rows if r["method"] in dict(PLOTTED)]
    with open(os.path.join(a.out, "table.md"), "w") as f:
        f.write("| demos | method | h | train runs | success | stage 1 / 2 / 3 per attempt | calls |\n")
        f.write("| --- | --- | --- | --- | --- | --- | --- |\n")
        for r in shown:
            att = " / ".join(f"{100 * float(r[k]):.1f}" for k in
                             ("stage1_attempt", "stage2_attempt", "stage3_attempt") if r.get(k))
            f.write(f"| {r['demos']} | {r['method']} | {r['h']} | {r['train_runs']} | "
                    f"{100 * float(r['success_mean']):.1f} ± {100 * float(r['success_std']):.1f}% | "
                    f"{att} | {float(r['calls_per_episode']):.1f} |\n")
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for method, label in PLOTTED:
        pts = sorted((r["demos"], 100 * float(r["success_mean"]), 100 * float(r["success_std"]))
                     for r in rows if r["method"] == method)
        if pts:
            ax.errorbar([p[0] for p in pts], [p[1] for p in pts], yerr=[p[2] for p in pts],
                        marker="o", capsize=3, label=label)
    ax.set_xlabel("demonstrations")
    ax.set_ylabel("success at sigma 0, %")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "success_vs_demos.png"), dpi=120)
    print(f"wrote {a.out}/table.csv, table.md, success_vs_demos.png ({len(rows)} rows)")


if __name__ == "__main__":
    main()
