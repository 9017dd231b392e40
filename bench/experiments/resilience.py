#!/usr/bin/python3
"""The resilience section of bench/experiments/run from one `chorus run` summary.
Usage: resilience.py SUMMARY.json RUN_DIR WALL_S COMMAND"""
import json
import os
import sys

import numpy as np

summary_path, run, wall, command = sys.argv[1:5]
s = json.load(open(summary_path))


def read_tum(p):
    return np.loadtxt(p, ndmin=2)


def align(e, g):
    me, mg = e.mean(0), g.mean(0)
    u, _, vt = np.linalg.svd((g - mg).T @ (e - me))
    d = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        d[2, 2] = -1
    r = u @ d @ vt
    return r, mg - r @ me


def matched(system, robots):
    """Per robot: its estimated and true positions at the shared timestamps."""
    out = {}
    for k in robots:
        ep = os.path.join(run, "trajectories", system, f"robot{k}.tum")
        gp = os.path.join(run, "trajectories", "gt", f"robot{k}.tum")
        if not (os.path.exists(ep) and os.path.exists(gp)):
            continue
        e, g = read_tum(ep), read_tum(gp)
        gi = {round(t * 1000): i for i, t in enumerate(g[:, 0])}
        idx = [(i, gi[round(t * 1000)]) for i, t in enumerate(e[:, 0]) if round(t * 1000) in gi]
        if idx:
            out[k] = (e[[a for a, _ in idx], 1:4], g[[b for _, b in idx], 1:4])
    return out


def ate(pairs):
    """Per robot RMSE and the team's, after one rigid alignment of all of `pairs`."""
    if not pairs:
        return {}, None
    R, t = align(np.vstack([p[0] for p in pairs.values()]), np.vstack([p[1] for p in pairs.values()]))
    sq = {k: np.sum((e @ R.T + t - g) ** 2, 1) for k, (e, g) in pairs.items()}
    team = float(np.sqrt(np.mean(np.concatenate(list(sq.values())))))
    return {k: float(np.sqrt(np.mean(v))) for k, v in sq.items()}, team


rmse, _ = ate(matched("dist", [r["robot"] for r in s["robots"] if r["in_global_frame"]]))
# The robots whose last process finished the mission (never killed, or restarted and finished):
# killed robots count with their last snapshot above, whose error can hide the others'.
finishers = [r for r in s["robots"] if r["trajectory"] == "trajectory.tum"]
finished = [r["robot"] for r in finishers]
_, dist_finished = ate(matched("dist", [r["robot"] for r in finishers if r["in_global_frame"]]))
_, cent_finished = ate(matched("cent", finished))
print("### Resilience: 3 of 8 robots killed mid-mission\n")
print(f"Command: `{command}` ({wall} s wall). Stop: {s['stop_reason']} at "
      f"{s['stopped_at_s']:.0f} s mission time (mission end {s['mission_end_s']:.0f} s).\n")
print("| robot | launches | killed (not restarted) | how its last process ended | trajectory used | "
      "in global frame | ATE under the team alignment (m) |")
print("| ---: | ---: | :---: | --- | --- | :---: | ---: |")
for r in s["robots"]:
    k = r["robot"]
    ended = r["last_exit"] + (" (stopped by the run)" if r["stopped_by_run"] else "")
    ate = f"{rmse[k]:.3f}" if k in rmse else "n/a"
    print(f"| {k} | {r['launches']} | {'yes' if r['killed'] else 'no'} | {ended} | "
          f"{r['trajectory']} | {'yes' if r['in_global_frame'] else 'no'} | {ate} |")
d, c = s["dist"], s["cent"]
fmt = lambda v, n=3: "n/a" if v is None else f"{v:.{n}f}"
print(f"\nTeam: Dist ATE {fmt(d['ate_m'])} m over {d['robots_in_global_frame']}/{d['robots']} robots, "
      f"Cent ATE {fmt(c['ate_m'])} m; {d['loops']} loop closures in the final graphs, "
      f"{d['optimizations']} distributed rounds. Notes from the run:\n")
for n in s.get("notes", []):
    print(f"- {n}")
print(f"\nThe {len(finished)} robots that finished ({', '.join(map(str, finished))}), each system "
      f"aligned over them alone: Dist ATE {fmt(dist_finished)} m, Cent ATE {fmt(cent_finished)} m.")
print("\n![resilience ATE over time](experiments/resilience_ate.png)\n")
