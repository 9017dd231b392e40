#!/usr/bin/python3
"""Table I and Table II (mean +- std over seeds) of one preset's `chorus sweep` for
bench/experiments/run. Usage: tables.py SWEEP.json PRESET ROBOTS WALL_S COMMAND"""
import json
import math
import os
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
# Cent at a base station at the origin under the scenario (the paper's centralized baseline):
# the cent_base block of each run folder's summary.json (`chorus run`, or `chorus cent-base DIR`
# for older runs). In Full and Random every robot reaches the base by the end: it is Cent.
run_dir = os.path.join(os.path.dirname(os.path.abspath(sweep_path)), "runs")
base_ate = {}
on_cent = {}  # dist_on_cent_robots: Dist's ATE over the robots Cent aligns
same_poses = {}  # (Dist, Cent at base) ATE over the poses the base holds, per run
for r in runs:
    if not r["ok"]:
        continue
    try:
        summary = json.load(open(os.path.join(run_dir, r["name"], "summary.json")))
    except (OSError, ValueError):
        continue
    for key, into in (("cent_base", base_ate), ("dist_on_cent_robots", on_cent)):
        if summary.get(key) is not None:
            into.setdefault(r["scenario"], []).append(summary[key])
    cb = summary.get("cent_base")
    if cb is not None:  # Dist and Cent at base on the same poses (all of them when same_as_cent)
        if cb.get("same_as_cent"):
            pair = (summary.get("dist", {}).get("ate_m"), cb.get("ate_m"))
        else:
            pair = (cb.get("dist_ate_on_base_poses_m"), cb.get("cent_ate_on_those_poses_m"))
        same_poses.setdefault(r["scenario"], []).append(pair)


def stat(xs, d):
    xs = [x for x in xs if isinstance(x, (int, float))]
    if not xs:
        return "n/a", None
    m = sum(xs) / len(xs)
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1)) if len(xs) > 1 else 0.0
    return f"{m:.{d}f} ± {sd:.{d}f}", m


if base_ate:
    print("\nCent at a base station at the origin under the same scenario (the paper's "
          "centralized baseline; `cent_base` in each run's summary.json: what the base receives "
          "while a robot is in its connected component, solved as Cent; in Full and Random every "
          "robot reaches it by the end, so it is Cent):\n")
    print("| scenario | # poses | # loops | ATE (m) | robots in global frame | robots that delivered everything | "
          "Dist ATE on the same poses (m) | Cent at base ATE on them (m) | seeds |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for g in j["groups"]:
        sc = g["group"].split(" / ")[0]
        bs = base_ate.get(sc, [])
        if not bs:
            continue
        full = [sum(1 for e in b.get("reached", {}).values() if e.get("all")) for b in bs]
        print(f"| {sc} | {stat([b.get('poses') for b in bs], 0)[0]} | {stat([b.get('loops') for b in bs], 0)[0]} | "
              f"{stat([b.get('ate_m') for b in bs], 3)[0]} | {stat([b.get('robots_in_global_frame') for b in bs], 1)[0]} | "
              f"{stat(full, 1)[0]} | {stat([p[0] for p in same_poses.get(sc, [])], 3)[0]} | "
              f"{stat([p[1] for p in same_poses.get(sc, [])], 3)[0]} | {len(bs)} |")
if on_cent:
    print("\nDist over only the robots Cent aligns (`dist_on_cent_robots`; Dist's ATE column "
          "counts every robot that says it is in the global frame, Cent's only the robots joined "
          "to robot 0 through loop closures its GNC kept):\n")
    print("| scenario | Dist ATE over Cent's robots (m) | Cent ATE (m) | runs where Dist has robots Cent does not align | seeds |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for g in j["groups"]:
        sc = g["group"].split(" / ")[0]
        os_ = on_cent.get(sc, [])
        if not os_:
            continue
        extra = sum(1 for o in os_ if o.get("left_out"))
        print(f"| {sc} | {stat([o.get('ate_m') for o in os_], 3)[0]} | {cell(g['metrics'], 'cent.ate_m', 3)} | "
              f"{extra} of {len(os_)} | {len(os_)} |")
print("\nRatios (of the means): Dist / Cent ATE; the same over only Cent's robots; Dist / Cent at "
      "the base station under the scenario, both on the poses the base holds; average "
      "optimization time:\n")
print("| scenario | ATE Dist / Cent | ATE Dist (Cent's robots) / Cent | ATE Dist / Cent at base | opt time avg Dist / Cent |")
print("| --- | ---: | ---: | ---: | ---: |")
for g in j["groups"]:
    m = g["metrics"]
    sc = g["group"].split(" / ")[0]
    def ratio(a, b):
        ca, cb = m.get(a), m.get(b)
        if not ca or not cb or ca["mean"] is None or cb["mean"] is None or cb["mean"] == 0:
            return "n/a"
        return f"{ca['mean'] / cb['mean']:.2f}"
    pairs = [p for p in same_poses.get(sc, []) if p[0] is not None and p[1] is not None]
    dm, bm = stat([p[0] for p in pairs], 3)[1], stat([p[1] for p in pairs], 3)[1]
    base_ratio = f"{dm / bm:.2f}" if bm and dm is not None else "n/a"
    om = stat([o.get("ate_m") for o in on_cent.get(sc, [])], 3)[1]
    cm = m.get("cent.ate_m", {}).get("mean")
    on_ratio = f"{om / cm:.2f}" if om is not None and cm else "n/a"
    print(f"| {sc} | {ratio('dist.ate_m', 'cent.ate_m')} | {on_ratio} | {base_ratio} | {ratio('dist.opt_time_avg_s', 'cent.opt_time_avg_s')} |")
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
