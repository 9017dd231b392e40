#!/usr/bin/env python3
"""Frame placements on partial evidence, offline.

Each run folder's final union graph (RUN/graph.g2o, written by `chorus run`) is cut to the first
fraction f of every robot's poses (and the loop closures among the poses kept), the way the team
saw it partway through the mission. `chorus optimize --init-only --json` then places the robots
with the robust initialization (the rules stage 1 uses) and says which it placed. A robot
placed in the global frame counts as wrong when its initial estimate is more than 20 m RMS off
both the ground truth and its own odometry with the true frame (RUN/mission/gt,
RUN/mission/odometry: the second leaves out the drift of the robots it was aligned to).

Usage: bench/experiments/placements.py [--chorus BIN] [--fractions 0.3,0.5,...] RUN...
Prints one line per fraction (robots placed, wrong by > 20 m and > 60 m, left out) and, with
--detail FILE, one line per run and fraction into FILE.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

import numpy as np

ROBOT_SHIFT = 56  # gtsam-style keys: the robot in the top byte


def cut_graph(src, fraction, dst):
    """Keep the poses with index < fraction * count of their robot, and the edges among them."""
    with open(src) as f:
        lines = f.read().split("\n")
    count = {}
    for line in lines:
        if line.startswith("VERTEX"):
            key = int(line.split()[1])
            r, i = key >> ROBOT_SHIFT, key & ((1 << ROBOT_SHIFT) - 1)
            count[r] = max(count.get(r, 0), i + 1)

    def keep(key):
        r, i = key >> ROBOT_SHIFT, key & ((1 << ROBOT_SHIFT) - 1)
        return i < fraction * count[r]

    out = []
    for line in lines:
        f = line.split()
        if not f:
            continue
        if f[0].startswith("VERTEX") or f[0] == "FIX":
            if keep(int(f[1])):
                out.append(line)
        elif f[0].startswith("EDGE"):
            if keep(int(f[1])) and keep(int(f[2])):
                out.append(line)
        else:
            out.append(line)
    with open(dst, "w") as f:
        f.write("\n".join(out) + "\n")


def positions(path):
    rows = []
    with open(path) as f:
        for line in f:
            if line.strip() and not line.startswith("#"):
                rows.append([float(v) for v in line.split()[1:4]])
    return np.array(rows)


def rms(a, b):
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--chorus", default=os.environ.get("CHORUS_BIN", "build/bin/chorus"))
    ap.add_argument("--fractions", default="0.2,0.3,0.4,0.5,0.6,0.7,0.8,1.0")
    ap.add_argument("--detail", help="write one line per run and fraction here")
    ap.add_argument("runs", nargs="+")
    a = ap.parse_args()
    fractions = [float(v) for v in a.fractions.split(",")]
    stats = {f: {"placed": 0, "wrong20": 0, "wrong60": 0, "left_out": 0} for f in fractions}
    detail = []
    with tempfile.TemporaryDirectory() as tmp:
        for run in a.runs:
            for path in ("graph.g2o", "mission/gt", "mission/odometry"):
                if not os.path.exists(os.path.join(run, path)):
                    sys.exit(f"placements: {run}: no {path} (a `chorus run` output folder?)")
            robots = sorted(int(m.group(1)) for m in
                            (re.match(r"robot(\d+)\.tum$", n) for n in
                             os.listdir(os.path.join(run, "mission/gt"))) if m)
            for f in fractions:
                cut = os.path.join(tmp, "cut.g2o")
                tum = os.path.join(tmp, f"tum-{f}")
                cut_graph(os.path.join(run, "graph.g2o"), f, cut)
                js = os.path.join(tmp, "init.json")
                p = subprocess.run([a.chorus, "optimize", cut, "--init-only",
                                    "-o", os.path.join(tmp, "init.g2o"), "--tum-dir", tum,
                                    "--json", js], capture_output=True, text=True)
                if p.returncode != 0:
                    sys.exit(f"placements: {run} at f={f}: chorus optimize failed: "
                             f"{p.stderr.strip().splitlines()[-1:]}")
                with open(js) as jf:
                    frames = json.load(jf)["frames"]
                placed = {fr["robot"]: fr["independent"] for fr in frames
                          if fr["aligned"] and not fr["reference"]}
                words = []
                for r in sorted(placed):
                    est = positions(os.path.join(tum, f"robot{r}.tum"))
                    gt = positions(os.path.join(run, f"mission/gt/robot{r}.tum"))[:len(est)]
                    odo = positions(os.path.join(run, f"mission/odometry/robot{r}.tum"))[:len(est)]
                    e = min(rms(est, gt), rms(est, odo))
                    s = stats[f]
                    s["placed"] += 1
                    s["wrong20"] += e > 20
                    s["wrong60"] += e > 60
                    words.append(f"{r}:{'!' if e > 20 else ''}{e:.0f}m({placed[r]} indep)")
                left = [r for r in robots if r != 0 and r not in placed]
                stats[f]["left_out"] += len(left)
                detail.append(f"{run} f={f:.1f} left out {left} placed {' '.join(words)}")
    for f in fractions:
        s = stats[f]
        print(f"f={f:.1f}: placed {s['placed']}, wrong by > 20 m {s['wrong20']}, > 60 m "
              f"{s['wrong60']}, left out {s['left_out']}")
    if a.detail:
        with open(a.detail, "w") as out:
            out.write("\n".join(detail) + "\n")


if __name__ == "__main__":
    main()
