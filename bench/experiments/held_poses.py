#!/usr/bin/python3
"""How much of Dist's error at the end of a run comes from stale held poses, offline.

A robot solves its trajectory with the other robots' poses held fixed at the values it last
received (its final graph, RUN/robots/robotK/graph.g2o, holds them). For every robot Dist placed
in the global frame, this solves that robot's part of its own final graph (its poses free, every
other robot's FIXed; the edges with at least one end of its own) twice with `chorus optimize
--init file` (TLS): once with the held values ("held", which gives back Dist's own estimate when
the last round converged) and once with the owners' final Dist estimates in their place
("fresh": what the robot would have solved had it heard from them at the end). Both sets of
trajectories are then scored together with `chorus eval` (SE(3)-aligned team ATE, as Dist's).

Usage: held_poses.py [--chorus BIN] RUN...
Prints, per run: Dist ATE, held, fresh, Cent ATE (m), over Dist's robots in the global frame,
and per robot the self-aligned and team-aligned RMSE of held and fresh.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

ROBOT_SHIFT = 56  # gtsam-style keys: 'a' + robot in the top byte
ROBOT_BASE = ord("a")


def decode(key):
    return (key >> ROBOT_SHIFT) - ROBOT_BASE, key & ((1 << ROBOT_SHIFT) - 1)


def tum_rows(path):
    with open(path) as f:
        return [line.split()[1:8] for line in f if line.strip() and not line.startswith("#")]


def write_part(graph_path, robot, replace, dst):
    """Robot `robot`'s part of its graph; other robots' vertices FIXed (values from `replace`)."""
    fixed = []
    with open(graph_path) as f, open(dst, "w") as out:
        for line in f:
            fields = line.split()
            if not fields:
                continue
            if fields[0].startswith("VERTEX"):
                owner, index = decode(int(fields[1]))
                if owner != robot:
                    fixed.append(fields[1])
                    rows = replace.get(owner)
                    if rows is not None:
                        if index >= len(rows):
                            sys.exit(f"held_poses: {graph_path}: pose {index} of robot {owner} "
                                     f"beyond its {len(rows)}-pose final estimate")
                        line = " ".join([fields[0], fields[1]] + rows[index]) + "\n"
            elif fields[0].startswith("EDGE"):
                a, b = decode(int(fields[1]))[0], decode(int(fields[2]))[0]
                if a != robot and b != robot:
                    continue
            out.write(line)
        for key in fixed:
            out.write(f"FIX {key}\n")


def evaluate(chorus, est, gt, tmp):
    js = os.path.join(tmp, "eval.json")
    p = subprocess.run([chorus, "eval", est, gt, "--allow-missing-robots", "--json", js],
                       capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"held_poses: chorus eval {est}: {p.stderr.strip().splitlines()[-1:]}")
    with open(js) as f:
        j = json.load(f)
    per = {r["robot"]: (r["self_aligned"]["rmse_m"], r["team_aligned"]["rmse_m"])
           for r in j["ate"]["robots"]}
    return j["ate_m"], per


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--chorus", default=os.environ.get("CHORUS_BIN", "build/bin/chorus"))
    ap.add_argument("runs", nargs="+")
    a = ap.parse_args()
    for run in a.runs:
        try:
            with open(os.path.join(run, "summary.json")) as f:
                summary = json.load(f)
        except (OSError, ValueError) as e:
            sys.exit(f"held_poses: {run}: no readable summary.json ({e})")
        placed = [r["robot"] for r in summary["robots"] if r.get("in_global_frame")]
        dist_dir = os.path.join(run, "trajectories", "dist")
        gt_dir = os.path.join(run, "trajectories", "gt")
        final = {r: tum_rows(os.path.join(dist_dir, f"robot{r}.tum")) for r in placed}
        with tempfile.TemporaryDirectory() as tmp:
            for variant in ("held", "fresh"):
                os.makedirs(os.path.join(tmp, variant))
            for r in placed:
                graph = os.path.join(run, "robots", f"robot{r}", "graph.g2o")
                for variant, replace in (("held", {}), ("fresh", final)):
                    part = os.path.join(tmp, f"part{r}.g2o")
                    write_part(graph, r, replace, part)
                    tum = os.path.join(tmp, f"tum{r}")
                    p = subprocess.run([a.chorus, "optimize", part, "--init", "file",
                                        "--tum-dir", tum], capture_output=True, text=True)
                    if p.returncode != 0:
                        sys.exit(f"held_poses: {run}: robot {r} ({variant}): chorus optimize "
                                 f"failed: {p.stderr.strip().splitlines()[-1:]}")
                    os.replace(os.path.join(tum, f"robot{r}.tum"),
                               os.path.join(tmp, variant, f"robot{r}.tum"))
            held, held_per = evaluate(a.chorus, os.path.join(tmp, "held"), gt_dir, tmp)
            fresh, fresh_per = evaluate(a.chorus, os.path.join(tmp, "fresh"), gt_dir, tmp)
        print(f"{os.path.basename(os.path.normpath(run))}: {len(placed)} robots placed; ATE (m) "
              f"Dist {summary['dist']['ate_m']:.3f}, held {held:.3f}, fresh {fresh:.3f}, "
              f"Cent {summary['cent']['ate_m']:.3f}")
        for r in placed:
            h, f = held_per[r], fresh_per[r]
            print(f"  robot {r}: held {h[0]:.2f} / {h[1]:.2f} m, fresh {f[0]:.2f} / {f[1]:.2f} m "
                  f"(self- / team-aligned)")


if __name__ == "__main__":
    main()
