#!/usr/bin/python3
"""The best cell of a `dehp sweep` CSV at one noise level: highest success, ties to more stage
progress. Prints the cell's key columns joined by commas (e.g. h_near,h_far,radius_mm).

    best_cell.py [--seed=S] SWEEP.csv SIGMA COLUMN [COLUMN ...]

--seed=S keeps only the cells whose first evaluation seed is S (a sweep CSV may hold cells of
tuning and of final seeds).
"""
import csv
import sys


def rank(r):
    """The rule's key for one sweep CSV row: success_mean, then the sum of stage*_mean."""
    return (float(r["success_mean"]),
            sum(float(v) for k, v in r.items() if k.startswith("stage") and k.endswith("_mean")))


def best(rows):
    """The rule: highest success_mean, ties to the larger sum of stage*_mean."""
    return max(rows, key=rank)


def main():
    args = sys.argv[1:]
    seed = None
    if args and args[0].startswith("--seed="):
        seed = int(args.pop(0)[len("--seed="):])
    if len(args) < 3:
        sys.exit("usage: best_cell.py [--seed=S] SWEEP.csv SIGMA COLUMN [COLUMN ...]")
    path, sigma, cols = args[0], float(args[1]), args[2:]
    rows = [r for r in csv.DictReader(open(path)) if float(r["noise"]) == sigma and
            (seed is None or int(r["seed"]) == seed)]
    if not rows:
        sys.exit(f"best_cell.py: no rows at noise {sigma}"
                 f"{'' if seed is None else f' and seed {seed}'} in {path}")
    print(",".join(best(rows)[c].replace(" ", ",") for c in cols))


if __name__ == "__main__":
    main()
