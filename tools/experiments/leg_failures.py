#!/usr/bin/env python3
"""Where leg_assembly's failed episodes end: a count by the leg's final pose.

Reads the stderr of `DEHP_EVAL_DEBUG=1 dehp eval --task=configs/leg_assembly_*.textproto
...`, whose "truncated env N: ..." lines hold the final observation of each episode
that ran out of time, and sorts each by where the leg ended. The observation layout
is actor/tasks/leg_assembly.h's: the leg's centre at [22, 25) and quaternion (w, x,
y, z) at [25, 29), the insert's recess floor at [36, 39); the leg is 100 mm long and
24 mm square, the tabletop's top 40 mm above the table.

  DEHP_EVAL_DEBUG=1 dehp eval ... 2> final.txt
  tools/experiments/leg_failures.py final.txt [--csv OUT.csv]
"""
import argparse
import math
import sys

LEG_HALF_LEN = 0.050
LEG_HALF = 0.012
TOP_HEIGHT = 0.040

CLASSES = (
    "upright where it stood (never lifted)",
    "lying on the table (knocked over or dropped before the tabletop)",
    "lying on the tabletop (dropped or tipped at the bore)",
    "upright in the bore (inserted, not screwed)",
    "upright at or above the bore, not in",
    "held above the table",
    "other",
)


def leg_axis(q):
    w, x, y, z = q
    return (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))


def classify(obs):
    leg, quat, floor = obs[22:25], obs[25:29], obs[36:39]
    ax = leg_axis(quat)
    tilt = math.degrees(math.acos(min(1.0, abs(ax[2]))))
    if ax[2] < 0:
        ax = tuple(-a for a in ax)
    bottom = [leg[i] - LEG_HALF_LEN * ax[i] for i in range(3)]
    off_axis = math.hypot(bottom[0] - floor[0], bottom[1] - floor[1])
    above_floor = bottom[2] - floor[2]
    from_floor_xy = math.hypot(leg[0] - floor[0], leg[1] - floor[1])
    lying = tilt > 60
    if lying and leg[2] < LEG_HALF + 0.015:
        name = CLASSES[1]
    elif lying and abs(leg[2] - (TOP_HEIGHT + LEG_HALF)) < 0.015:
        name = CLASSES[2]
    elif tilt < 15 and off_axis < 0.005 and above_floor < 0.010:
        name = CLASSES[3]
    elif tilt < 15 and off_axis < 0.025 and above_floor < 0.080:
        name = CLASSES[4]
    elif tilt < 15 and abs(leg[2] - LEG_HALF_LEN) < 0.005 and from_floor_xy > 0.05:
        name = CLASSES[0]
    elif leg[2] > LEG_HALF_LEN + 0.01:
        name = CLASSES[5]
    else:
        name = CLASSES[6]
    return name, tilt, off_axis * 1000, above_floor * 1000


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("debug", help="stderr of DEHP_EVAL_DEBUG=1 dehp eval")
    ap.add_argument("--csv", help="also write one row per failed episode")
    args = ap.parse_args()
    rows = []
    with open(args.debug) as f:
        for n, line in enumerate(f, 1):
            if not line.startswith("truncated env"):
                continue
            try:
                obs = [float(t) for t in line.split(":", 1)[1].split()]
            except ValueError:
                sys.exit(f"{args.debug}:{n}: not a list of numbers: {line[:60]!r}")
            if len(obs) != 43:
                sys.exit(f"{args.debug}:{n}: {len(obs)} values, not leg_assembly's 43")
            rows.append(classify(obs))
    if not rows:
        sys.exit(f"{args.debug}: no 'truncated env' lines (was DEHP_EVAL_DEBUG=1 set?)")
    print(f"{len(rows)} failed episodes:")
    for c in CLASSES:
        k = sum(r[0] == c for r in rows)
        if k:
            print(f"  {k:4d}  {100 * k / len(rows):5.1f}%  {c}")
    if args.csv:
        with open(args.csv, "w") as f:
            f.write("class,tilt_deg,bottom_off_axis_mm,bottom_above_floor_mm\n")
            for r in rows:
                f.write(f'"{r[0]}",{r[1]:.1f},{r[2]:.1f},{r[3]:.1f}\n')


if __name__ == "__main__":
    main()
