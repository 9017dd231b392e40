#!/usr/bin/env python3
"""Renders docs/benchmarks/distributed.md from bench/distributed/run's frame_init_bench JSONs.

Usage: report.py WORKDIR OUTPUT.md WALL_S COMMIT BUILD_DIR CONFIGS SEEDS
"""
import datetime
import json
import os
import statistics
import sys

# A robot in the global frame is "wrong" when its position RMSE in robot 0's frame (robot 0's
# own SE(3) alignment to the ground truth) exceeds this: a frame off by an aliased stretch is
# tens of metres off, drift after optimization stays within a few metres on these missions.
WRONG_M = 20.0
SYSTEMS = [("before", "Dist before"), ("after", "Dist after"), ("cent", "Cent")]


def wrong(system):
    per = system["rmse_in_robot0_frame_m"]
    return [r for r in system["in_frame"] if r != 0 and per[str(r)] > WRONG_M]


def worse_than_cent(system, cent):
    """In-frame robots (not 0) more than WRONG_M further off in robot 0's frame than in Cent's
    solve, or off by more than WRONG_M where Cent leaves them out."""
    per, cper = system["rmse_in_robot0_frame_m"], cent["rmse_in_robot0_frame_m"]
    out = []
    for r in system["in_frame"]:
        if r == 0:
            continue
        ref = cper[str(r)] if r in cent["in_frame"] else 0.0
        if per[str(r)] > ref + WRONG_M:
            out.append(r)
    return out


def fmt_robots(robots):
    return ",".join(str(r) for r in robots) if robots else "-"


def main():
    wd, out, wall, commit, build, configs, seeds = sys.argv[1:8]
    rows = []
    for cfg in configs.split():
        preset, robots, path = cfg.split(":")
        for seed in seeds.split():
            name = f"{preset}-{path or 'paper'}-s{seed}"
            with open(os.path.join(wd, name + ".json")) as f:
                j = json.load(f)
            with open(os.path.join(wd, name + ".cmd")) as f:
                cmd = f.read().strip()
            with open(os.path.join(wd, name + ".time")) as f:
                t = float(f.read().split()[-1])
            rows.append((preset, path or "preset", int(robots), seed, j, cmd, t))

    now = datetime.datetime.utcnow().strftime("%Y-%m-%d %H:%M UTC")
    L = []
    L.append("### Frame initialization\n")
    L.append(
        f"Measured {now} with `bench/distributed/run` (commit {commit} plus the working tree, "
        f"build `{build}`, {wall} s wall) on this 2-core machine shared with other builds. Each "
        "mission is `chorus simulate --preset P --robots N --seed S [--path-length 200]` "
        "(path: the preset's own length, the paper-size mission, or 200 m); "
        "`frame_init_bench DIR` then runs the distributed back-end in one process "
        "(`distributed::RunTeam`, robots start in their odometry frames) twice, with stage 1 "
        "as before this change (the paper's >= 3 independent inliers by pose spacing, no "
        "single-revisit rule, no re-check: `min_separation_m = 0`, "
        "`single_revisit_min_inliers = 0`, `recheck = false`) and with the current defaults, "
        "and the centralized solve of the same graph (`CentralizedEquivalent` of the current "
        "defaults: robust init + GNC; the robust init applies stage 1's hypothesis and "
        "acceptance rules through the same code, `EvaluateFrameHypotheses` in "
        "`solver/frame_consensus.h`, with one re-check pass of single-revisit frames against the "
        "final frame instead of stage 1's running re-checks, and the loop closures between the "
        "frame and a robot it leaves out start GNC gated out).\n")
    L.append(
        "Columns: *reachable* = robots joined to robot 0 by true inter-robot loop closures "
        "(what could be aligned); *in frame* = Dist: robots stage 1 aligned, Cent: robots "
        "joined to robot 0 by inter-robot loop closures GNC kept (weight >= 0.5); *wrong* = "
        f"robots in the frame whose position RMSE in robot 0's frame exceeds {WRONG_M:g} m "
        "(robot 0's own SE(3) alignment to the ground truth; on the ~1 km paper-size paths "
        "that alignment's rotation error alone moves far robots by tens of metres, so read it "
        "with the next column); *worse than Cent* = Dist robots in the frame more than "
        f"{WRONG_M:g} m further off in robot 0's frame than in Cent's solve (or than 0 where "
        "Cent leaves them out); *ATE* = position RMSE over the "
        "robots in the frame under one SE(3) team alignment (as `chorus dpgo`'s and "
        "`chorus run`'s Dist ATE); *Dist compute* = wall time all agents spent computing "
        "(`TeamRunResult::total_compute_s`: stage 1, its re-checks and stage 2); *bench time* = "
        "wall time of `frame_init_bench` (both Dist runs and Cent).\n")
    L.append(
        "Stage 1 now (`src/distributed/frame_init.cpp`, `agent.cpp`; defaults in "
        "`FrameInitOptions`): every candidate frame seeds a hypothesis (the candidates that "
        "agree with it within the drift model); the best has the most independent members, "
        "where members count as independent only when their own poses are "
        "`min_separation_poses` = 5 poses *and* `min_separation_m` = 10 m apart along the path. "
        "It is accepted with >= `min_inliers` = 3 independent members (the paper's rule), or as "
        "a single revisit with >= `single_revisit_min_inliers` = 4 members when the strongest "
        "hypothesis with a different frame (sharing at most half its members) has at most "
        "`single_revisit_max_competitor_ratio` = 0.25 of its members. Robots align through any "
        "robot already in the frame (chains). An aligned robot re-checks whenever loop closures "
        "or neighbour poses arrive between rounds: it compares the best hypothesis with the "
        "support of its accepted frame (applied to its odometry) and re-aligns when the best is "
        "a different frame with >= `realign_margin` = 2 more independent members; it ignores "
        "robots in the frame through it and robots hanging on a weaker single-revisit root "
        "(`StatusMsg::frame_root`), and a re-alignment bumps `StatusMsg::frame_epoch`, which "
        "voids the drift-gate decisions others took against its old poses.\n")
    head = ("| preset | path | seed | reachable | in frame: before / after / Cent | "
            "wrong: before / after / Cent | worse than Cent: before / after | "
            "ATE (m): before / after / Cent | Dist compute (s): before / after | "
            "bench time (s) |")
    L.append(head)
    L.append("| --- | --- | ---: | ---: | --- | --- | --- | --- | --- | ---: |")
    totals = {}
    for preset, path, robots, seed, j, cmd, t in rows:
        reach = len(j["reachable"])
        inf = [len(j[s]["in_frame"]) for s, _ in SYSTEMS]
        wr = [wrong(j[s]) for s, _ in SYSTEMS]
        ate = [j[s]["ate_m"] for s, _ in SYSTEMS]
        wc = [worse_than_cent(j[s], j["cent"]) for s in ("before", "after")]
        L.append(
            f"| {preset} | {path} | {seed} | {reach}/{robots} | "
            + " / ".join(str(x) for x in inf) + " | "
            + " / ".join(fmt_robots(w) for w in wr) + " | "
            + " / ".join(fmt_robots(w) for w in wc) + " | "
            + " / ".join(f"{a:.2f}" for a in ate) + " | "
            + f"{j['before']['compute_s']:.1f} / {j['after']['compute_s']:.1f} | {t:.0f} |")
        k = (preset, path)
        tot = totals.setdefault(k, {"reach": 0, "n": 0, "in": [0, 0, 0], "wrong": [0, 0, 0],
                                    "worse": [0, 0], "ate": [[], [], []], "robots": 0})
        tot["worse"][0] += len(wc[0])
        tot["worse"][1] += len(wc[1])
        tot["reach"] += reach
        tot["robots"] += robots
        tot["n"] += 1
        for i in range(3):
            tot["in"][i] += inf[i]
            tot["wrong"][i] += len(wr[i])
            tot["ate"][i].append(ate[i])
    L.append("")
    L.append("Per preset and path, over the seeds (robot counts summed, ATE median):\n")
    L.append("| preset | path | seeds | reachable | in frame: before / after / Cent | "
             "wrong: before / after / Cent | worse than Cent: before / after | "
             "median ATE (m): before / after / Cent |")
    L.append("| --- | --- | ---: | ---: | --- | --- | --- | --- |")
    for (preset, path), tot in totals.items():
        L.append(
            f"| {preset} | {path} | {tot['n']} | {tot['reach']}/{tot['robots']} | "
            + " / ".join(str(x) for x in tot["in"]) + " | "
            + " / ".join(str(x) for x in tot["wrong"]) + " | "
            + " / ".join(str(x) for x in tot["worse"]) + " | "
            + " / ".join(f"{statistics.median(a):.2f}" for a in tot["ate"]) + " |")
    L.append("")
    L.append("Commands (each mission; `frame_init_bench` is `" + build +
             "/bench/frame_init_bench`):\n")
    L.append("```")
    for preset, path, robots, seed, j, cmd, t in rows:
        L.append(cmd.replace(wd + "/", "DIR/"))
    L.append("```")
    section = "\n".join(L) + "\n\n"

    # Keep whatever else the file holds; replace only this section.
    text = open(out).read() if os.path.exists(out) else "## Distributed back-end\n\n"
    marker = "### Frame initialization"
    if marker in text:
        start = text.index(marker)
        nxt = text.find("\n### ", start + len(marker))
        text = text[:start] + section + (text[nxt + 1:] if nxt >= 0 else "")
    else:
        text = text.rstrip("\n") + "\n\n" + section
    with open(out, "w") as f:
        f.write(text)


if __name__ == "__main__":
    main()
