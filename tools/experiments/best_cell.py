#!/usr/bin/python3
"""The best cell of a `dehp sweep` CSV at one noise level: highest success, ties to more stage
progress. Prints the cell's key columns joined by commas (e.g. h_near,h_far,radius_mm).

    best_cell.py SWEEP.csv SIGMA COLUMN [COLUMN ...]
"""
import csv
import sys


def best(rows):
    """The rule: highest success_mean, ties to the larger sum of stage*_mean."""
    stages = lambda r: sum(float(v) for k, v in r.items()
                           if k.startswith("stage") and k.endswith("_mean"))
    return max(rows, key=lambda r: (float(r["success_mean"]), stages(r)))


def main():
    path, sigma, cols = sys.argv[1], float(sys.argv[2]), sys.argv[3:]
    rows = [r for r in csv.DictReader(open(path)) if float(r["noise"]) == sigma]
    if not rows:
        sys.exit(f"best_cell.py: no rows at noise {sigma} in {path}")
    print(",".join(best(rows)[c].replace(" ", ",") for c in cols))


if __name__ == "__main__":
    main()
