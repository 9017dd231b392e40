#!/usr/bin/python3
"""Table I and Table II (mean +- std over seeds) of one preset's `chorus sweep` for
bench/experiments/run. Usage: tables.py SWEEP.json PRESET ROBOTS WALL_S COMMAND"""
import json
import math
import sys

sweep_path, preset, robots, wall, command = sys.argv[1:6]
j = json.load(open(sweep_path))
runs = j["runs"]
ok = sum(r["ok"] for r in runs)


def cell(m, key, d=2, scale=1.0):
    c = m.get(key)
    if not c or c["n"] == 0 or c["mean"] is None:
        return "n/a"
    return f"{c['mean'] * scale:.{d}f} ± {c['std'] * scale:.{d}f}"


print(f"### {preset} ({robots} robots)\n")
print(f"Command: `{command}` ({ok}/{len(runs)} runs ok, {wall} s wall for the whole sweep).\n")
print("Table I (front-end and back-end):\n")
print("| scenario | system | # loops | % inliers | # poses | # iters max | # iters median | "
      "opt time max (s) | opt time avg (s) | ATE (m) | robots in global frame | backlog at end | seeds |")
print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
for g in j["groups"]:
    m = g["metrics"]
    sc = g["group"].split(" / ")[0]
    n = max(c["n"] for c in m.values())
    print(f"| {sc} | Dist | {cell(m, 'dist.loops', 0)} | {cell(m, 'dist.inlier_fraction', 1, 100)} | "
          f"{cell(m, 'dist.poses', 0)} | {cell(m, 'dist.iterations_max', 0)} | "
          f"{cell(m, 'dist.iterations_median', 0)} | {cell(m, 'dist.opt_time_max_s', 3)} | "
          f"{cell(m, 'dist.opt_time_avg_s', 3)} | {cell(m, 'dist.ate_m', 3)} | "
          f"{cell(m, 'dist.robots_in_global_frame', 1)} | {cell(m, 'dist.backlog_at_end', 0)} | {n} |")
    print(f"| {sc} | Cent | {cell(m, 'dist.loops', 0)} | {cell(m, 'dist.inlier_fraction', 1, 100)} | "
          f"{cell(m, 'dist.poses', 0)} | - | - | {cell(m, 'cent.opt_time_max_s', 3)} | "
          f"{cell(m, 'cent.opt_time_avg_s', 3)} | {cell(m, 'cent.ate_m', 3)} | "
          f"{cell(m, 'cent.robots_in_global_frame', 1)} | 0 | {n} |")
print("\nRatios (of the means): Dist / Cent ATE and average optimization time:\n")
print("| scenario | ATE Dist / Cent | opt time avg Dist / Cent |")
print("| --- | ---: | ---: |")
for g in j["groups"]:
    m = g["metrics"]
    sc = g["group"].split(" / ")[0]
    def ratio(a, b):
        ca, cb = m.get(a), m.get(b)
        if not ca or not cb or ca["mean"] is None or cb["mean"] is None or cb["mean"] == 0:
            return "n/a"
        return f"{ca['mean'] / cb['mean']:.2f}"
    print(f"| {sc} | {ratio('dist.ate_m', 'cent.ate_m')} | {ratio('dist.opt_time_avg_s', 'cent.opt_time_avg_s')} |")
print("\nTable II (communication, averaged over directed links; delay = publish -> delivery "
      "when the robots log it, else ENet RTT/2):\n")
print("| scenario | delay max (s) | delay avg (s) | bandwidth max (MB/s) | bandwidth avg (MB/s) | % drop |")
print("| --- | ---: | ---: | ---: | ---: | ---: |")
for g in j["groups"]:
    m = g["metrics"]
    sc = g["group"].split(" / ")[0]
    print(f"| {sc} | {cell(m, 'link_average.delay_max_s', 3)} | {cell(m, 'link_average.delay_avg_s', 4)} | "
          f"{cell(m, 'link_average.bandwidth_max_mb_per_s', 4)} | {cell(m, 'link_average.bandwidth_avg_mb_per_s', 4)} | "
          f"{cell(m, 'link_average.packet_drop_pct', 2)} |")
failed = [r for r in runs if not r["ok"]]
if failed:
    print("\nFailed runs: " + "; ".join(f"{r['name']}: {r.get('error', '?')}" for r in failed))
print(f"\nATE over time (first seed): " + ", ".join(
    f"![{preset} {sc}](experiments/{preset}_{sc}_ate.png)"
    for sc in sorted({r['scenario'] for r in runs})) + "\n")
