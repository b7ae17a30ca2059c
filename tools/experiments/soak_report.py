#!/usr/bin/env python3
"""Report of tools/experiments/soak.sh: RSS growth, throughput drift, chunk accounting.

    soak_report.py OUT RUN_DIR MINUTES   (prints Markdown)

OUT holds samples.csv and events.csv; RUN_DIR is the `dehp train --out` directory.
"""
import csv
import json
import os
import platform
import re
import statistics
import sys


def lifetimes(rows):
    """Samples grouped by (process, pid): one list per process lifetime."""
    out = {}
    for r in rows:
        if not r["rss_kb"]:
            continue
        out.setdefault((r["process"], r["pid"]), []).append(r)
    return out


def growth(samples):
    """(first-fifth peak, last-fifth peak, growth %, span s) after 60 s warm-up.

    Peaks, not medians: an actor's RSS swings within each iteration (it
    collects, then hands memory back with malloc_trim after delivering), so a
    median depends on where the 10 s samples fall; a leak raises the peak.
    """
    t0 = float(samples[0]["time_s"])
    s = [r for r in samples if float(r["time_s"]) >= t0 + 60]
    if len(s) < 10:
        return None
    k = max(1, len(s) // 5)
    first = max(int(r["rss_kb"]) for r in s[:k])
    last = max(int(r["rss_kb"]) for r in s[-k:])
    return first, last, 100.0 * (last - first) / first, float(s[-1]["time_s"]) - float(s[0]["time_s"])


def main():
    out, run, minutes = sys.argv[1], sys.argv[2], float(sys.argv[3])
    rows = list(csv.DictReader(open(os.path.join(out, "samples.csv"))))
    events = list(csv.DictReader(open(os.path.join(out, "events.csv"))))
    cpu = "unknown"
    for line in open("/proc/cpuinfo"):
        if line.startswith("model name"):
            cpu = line.split(":", 1)[1].strip()
            break
    flags = open("/proc/cpuinfo").read()
    simd = "AVX-512" if " avx512f" in flags else ("AVX2" if " avx2" in flags else "no AVX2")
    print(f"# Soak test: `dehp train`, {minutes:.0f} minutes\n")
    print(f"Machine: {cpu} ({simd}), {os.cpu_count()} cores, {platform.platform()}.")
    kills = [e["event"] for e in events]
    print(f"Events: {sum('kill actor' in k for k in kills)} actor SIGKILLs, "
          f"{sum('kill learner' in k for k in kills)} learner SIGKILLs; {kills[-1] if kills else ''}.\n")

    print("## Memory (RSS) within each process's last lifetime\n")
    print("| process | samples | span (s) | peak RSS, first fifth (MB) | peak RSS, last fifth (MB) | growth | goal < 5% |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    life = lifetimes(rows)
    ok_all = True
    for proc in ["learner", "actor-0", "actor-1"]:
        mine = [v for (p, _), v in life.items() if p == proc]
        if not mine:
            print(f"| {proc} | 0 | | | | | no samples |")
            ok_all = False
            continue
        last = max(mine, key=lambda v: float(v[-1]["time_s"]))
        longest = max(mine, key=len)
        for label, v in (("last", last), ("longest", longest)):
            g = growth(v)
            if g is None:
                print(f"| {proc} ({label} lifetime) | {len(v)} | | | | | too short |")
                continue
            ok = g[2] < 5.0
            ok_all &= ok
            print(f"| {proc} ({label} lifetime) | {len(v)} | {g[3]:.0f} | {g[0] / 1024:.1f} | "
                  f"{g[1] / 1024:.1f} | {g[2]:+.2f}% | {'met' if ok else 'NOT met'} |")
            if last is longest:
                break

    print("\n## Throughput\n")
    sps = [(float(r["time_s"]), float(r["env_steps_per_second"])) for r in rows
           if r["process"] == "learner" and r["env_steps_per_second"] not in ("", "0.0")]
    if len(sps) >= 6:
        k = len(sps) // 3
        a = statistics.median(v for _, v in sps[:k])
        b = statistics.median(v for _, v in sps[-k:])
        print(f"Median env steps/s (learner status, non-zero samples): first third {a:.0f}, "
              f"last third {b:.0f}, drift {100 * (b - a) / a:+.1f}%.")
    else:
        print("Too few throughput samples.")

    print("\n## Chunk accounting\n")
    if not os.path.exists(os.path.join(run, "run", "metrics.jsonl")):
        print(f"(run directory {run} not available)")
        print(f"\nVerdict: memory goal {'met' if ok_all else 'NOT met'}.")
        return
    learned = {}
    for line in open(os.path.join(run, "run", "metrics.jsonl")):
        m = json.loads(line)
        learned[m["version"] - 1] = m["chunks"]  # iteration i learned version i's chunks
    sent = {}
    pat = re.compile(r"dehp-actor (\S+): sent (\d+) chunks of version (\d+)")
    for a in ("actor-0", "actor-1"):
        path = os.path.join(run, "logs", f"{a}.log")
        if not os.path.exists(path):
            continue
        for line in open(path):
            m = pat.search(line)
            if m:
                sent[(m.group(1), int(m.group(3)))] = int(m.group(2))  # the last delivery counts
    bad = []
    checked = 0
    for v, n in sorted(learned.items()):
        s = sum(c for (a, ver), c in sent.items() if ver == v)
        checked += 1
        if s != n:
            bad.append((v, n, s))
    total = sum(learned.values())
    print(f"{checked} versions learned, {total} chunks in metrics.jsonl. Versions whose learned "
          f"chunks differ from the actors' last delivery of that version: {len(bad)}.")
    for v, n, s in bad[:10]:
        print(f"- version {v}: learned {n}, actors' last deliveries {s}")
    print(f"\nVerdict: memory goal {'met' if ok_all else 'NOT met'}; accounting "
          f"{'exact' if not bad else 'NOT exact'}.")


if __name__ == "__main__":
    main()
