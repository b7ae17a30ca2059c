#!/usr/bin/python3
"""The best cell of a `dehp sweep` CSV at one noise level: highest success, ties to more stage
progress. Prints the cell's key columns joined by commas (e.g. h_near,h_far,radius_mm).

    best_cell.py SWEEP.csv SIGMA COLUMN [COLUMN ...]
"""
import csv
import sys

path, sigma, cols = sys.argv[1], float(sys.argv[2]), sys.argv[3:]
rows = [r for r in csv.DictReader(open(path)) if float(r["noise"]) == sigma]
if not rows:
    sys.exit(f"best_cell.py: no rows at noise {sigma} in {path}")
stages = lambda r: sum(float(v) for k, v in r.items() if k.startswith("stage") and k.endswith("_mean"))
best = max(rows, key=lambda r: (float(r["success_mean"]), stages(r)))
print(",".join(best[c].replace(" ", ",") for c in cols))
