#!/usr/bin/env python3
"""The two-phase oracle's screening CSV (tools/experiments/table1_oracle.sh) as grids.

    oracle_table.py SCREEN.csv [OUT.md]

For every noise level and radius: a grid of success (%) with h_near down and h_far across,
the fixed-h cells (h_near == h_far) on its diagonal, and the best cell with its stage rates
and denoiser calls per episode. Writes OUT.md when given, and prints it.
"""
import csv
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from best_cell import best as best_cell  # noqa: E402  the rule that picks the final cell


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    rows = list(csv.DictReader(open(sys.argv[1])))
    if not rows:
        sys.exit(f"{sys.argv[1]}: no rows")
    lines = [f"# Two-phase oracle screening ({sys.argv[1]})", ""]
    lines.append(f"{rows[0]['episodes']} episodes x {rows[0]['seeds']} seed(s) from seed "
                 f"{rows[0]['seed']}, policy CRC {rows[0]['policy_crc32c']}. Success in %; "
                 "h_near (within the radius of the current hole) down, h_far across; the "
                 "diagonal is fixed h. A blank cell has not run.")
    noises = sorted({r["noise"] for r in rows}, key=float)
    for noise in noises:
        at = [r for r in rows if r["noise"] == noise]
        hs = sorted({int(r["h_near"]) for r in at} | {int(r["h_far"]) for r in at})
        for radius in sorted({r["radius_mm"] for r in at}, key=float):
            cells = {(int(r["h_near"]), int(r["h_far"])): r for r in at
                     if r["radius_mm"] == radius}
            lines += ["", f"## sigma {noise}, radius {radius} mm ({len(cells)} cells)", ""]
            lines.append("| h_near \\ h_far | " + " | ".join(str(h) for h in hs) + " |")
            lines.append("| --- " * (len(hs) + 1) + "|")
            for hn in hs:
                vals = []
                for hf in hs:
                    r = cells.get((hn, hf))
                    vals.append("" if r is None else f"{100 * float(r['success_mean']):.1f}")
                lines.append(f"| {hn} | " + " | ".join(vals) + " |")
        best = best_cell(at)
        lines += ["", f"Best at sigma {noise} ({len(at)} cells): h_near {best['h_near']}, "
                      f"h_far {best['h_far']}, radius {best['radius_mm']} mm: "
                      f"{100 * float(best['success_mean']):.1f}% (stages "
                      f"{100 * float(best['stage1_mean']):.1f} / "
                      f"{100 * float(best['stage2_mean']):.1f} / "
                      f"{100 * float(best['stage3_mean']):.1f}%), "
                      f"{float(best['calls_per_episode']):.1f} calls per episode."]
    text = "\n".join(lines) + "\n"
    if len(sys.argv) == 3:
        with open(sys.argv[2], "w") as f:
            f.write(text)
    sys.stdout.write(text)


if __name__ == "__main__":
    main()
