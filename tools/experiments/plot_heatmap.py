#!/usr/bin/env python3
"""The paper's execution-horizon heatmaps from `dehp eval --head --out=EVAL.json`.

    plot_heatmap.py TRACE.json EVAL.json STEM

TRACE.json (written beside EVAL.json) holds pi_len(.|s, a) at every decision of one
evaluation episode. Writes
  STEM_heatmap.png  pi_len over the episode's time steps (h vertical, time horizontal;
                    each decision's distribution spans the steps it executed), the chosen h
                    as a line, and a marker where each stage completes;
  STEM_phases.png   over all evaluation episodes: mean chosen h per task phase, and mean
                    chosen h against the distance of the current peg to its hole.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    trace_path, eval_path, stem = sys.argv[1:]
    trace = json.load(open(trace_path))
    ev = json.load(open(eval_path))
    H = trace["horizon"]
    decs = trace["decisions"]
    if not decs:
        sys.exit("plot_heatmap.py: the trace holds no decisions")
    T = decs[-1]["t"] + decs[-1]["executed"]
    img = np.zeros((H, T))
    chosen_t, chosen_h, stage_t = [], [], []
    prev_stages = 0
    for d in decs:
        t0, t1 = d["t"], d["t"] + d["executed"]
        img[:, t0:t1] = np.asarray(d["probs"])[:, None]
        chosen_t += [t0, t1]
        chosen_h += [d["h"], d["h"]]
        if d["stages_done"] > prev_stages:
            stage_t.append((t1, d["stages_done"]))
            prev_stages = d["stages_done"]

    fig, ax = plt.subplots(figsize=(10, 3.6))
    im = ax.imshow(img, origin="lower", aspect="auto", cmap="viridis",
                   extent=(0, T, 0.5, H + 0.5), vmin=0, vmax=max(img.max(), 1e-6))
    ax.plot(chosen_t, chosen_h, color="w", lw=0.8, alpha=0.8, label="chosen h")
    for t, k in stage_t:
        ax.axvline(t, color="r", ls="--", lw=1)
        ax.text(t, H + 0.4, f"stage {k}", color="r", fontsize=8, ha="right", va="top")
    ax.set_xlabel("time step")
    ax.set_ylabel("execution horizon h")
    ax.set_title(f"{trace['task']}: π_len(h | s, a) over one evaluation episode")
    fig.colorbar(im, ax=ax, label="probability")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(stem + "_heatmap.png", dpi=120)
    plt.close(fig)

    agg = ev.get("decisions", {})
    phases = [p for p in agg.get("h_by_phase", []) if p["mean_h"] is not None]
    bins = [b for b in agg.get("h_vs_target_distance", []) if b["mean_h"] is not None]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.6))
    a1.bar([p["phase"] for p in phases], [p["mean_h"] for p in phases], color="C0")
    for i, p in enumerate(phases):
        a1.text(i, p["mean_h"], f"{int(p['decisions'])}", ha="center", va="bottom", fontsize=7)
    a1.set_ylabel("mean chosen h")
    a1.set_title("by task phase (decisions on top)")
    a1.set_ylim(0, H)
    labels = [f"{b['from_mm']:g}-{b['to_mm']:g}" if b["to_mm"] is not None else f">{b['from_mm']:g}"
              for b in bins]
    if not bins:  # a task without a distance feature (grouped by stage instead)
        a2.axis("off")
        a2.text(0.5, 0.5, "no distance-to-target feature for this task", ha="center",
                va="center", transform=a2.transAxes)
    a2.plot(range(len(bins)), [b["mean_h"] for b in bins], "o-", color="C1")
    a2.set_xticks(range(len(bins)), labels)
    a2.set_xlabel("current peg to its hole, xy (mm)")
    a2.set_ylabel("mean chosen h")
    a2.set_title("by distance to the target")
    a2.set_ylim(0, H)
    fig.suptitle(f"{trace['task']}: chosen h over {ev['episodes_per_seed']} x {ev['num_seeds']} "
                 f"evaluation episodes, σ = {ev['action_noise']:g}")
    fig.tight_layout()
    fig.savefig(stem + "_phases.png", dpi=120)
    plt.close(fig)
    print(f"  wrote {stem}_heatmap.png and {stem}_phases.png")


if __name__ == "__main__":
    main()
