#!/usr/bin/env python3
"""Formats the results of bench/dpgo/run (JSON summaries of `chorus dpgo`) as markdown.

Usage: report.py SCRATCH_DIR CHORUS_BIN > docs/benchmarks/dpgo.md
"""
import datetime
import json
import os
import statistics
import sys

W, BIN = sys.argv[1], sys.argv[2]


def load(name):
    path = os.path.join(W, name)
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)


def cmd(name):
    with open(os.path.join(W, name + ".cmd")) as f:
        return f.read().strip().replace(W, "$W")


def wall_mem(name):
    with open(os.path.join(W, name + ".time")) as f:
        t, kib = f.read().split()[-2:]
    return float(t), int(kib) / 1024.0


def main_round(j):
    return max(j["rounds"], key=lambda r: r["iterations"])


def mb(b):
    return b / 1e6


def its_to(j, f_ref, tol=1e-3):
    """Iterations (over all rounds, in order) until (f - f_ref) / f_ref < tol; and the curve."""
    curve, total = [], 0
    for r in j["rounds"]:
        h = r["cost_history"]
        for k, f in enumerate(h):
            if k == 0 and curve:
                continue  # a round's initial cost is the previous round's final one
            curve.append((total + k, (f - f_ref) / f_ref))
        total += max(len(h) - 1, 0)
    hit = next((k for k, s in curve if s < tol), None)
    return hit, curve


out = []
p = out.append
p("## dpgo: distributed robust back-end")
p("")
p(f"Measured on {datetime.date.today()} on this machine (2 shared cores) by `bench/dpgo/run`"
  f" with `{BIN}`; `$W` is the scratch directory `build/bench-dpgo`. All robots run in one process"
  " (`chorus dpgo`, in-memory driver); *compute* is the wall time all agents spent computing,"
  " summed over robots (what one core would need), against the centralized solver's wall time"
  " in the same run. Iterations are leader iterations of distributed Gauss-Newton/LM (one"
  " exchange of reduced systems and one step each); bytes are the encoded messages.")
p("")

# 1. Kimera tunnels.
k = load("kimera.json")
if k:
    r = main_round(k)
    its = [x["iterations"] for x in k["rounds"]]
    p("### Kimera-Multi tunnels, 8 robots: agreement with centralized GNC")
    p("")
    p(f"`{cmd('kimera')}`")
    p("")
    p("| | Chorus distributed | centralized GNC (reference) | mit-acl/dpgo (Kimera-Multi settings) |")
    p("|---|---|---|---|")
    p(f"| iterations | {sum(its)} (main round {r['iterations']}, {r['gnc_iterations']} GNC steps;"
      f" {len(its)} rounds) | {k['reference']['lm_iterations']} LM, {k['reference']['gnc_iterations']} GNC | 665 |")
    p(f"| trajectory RMSE to the reference | {k['rmse_to_reference_m']:.4f} m | - | 1.6 m |")
    p(f"| identical inlier decisions | {100 * k['decision_agreement']:.2f}% | - | no loop closure above 0.5 |")
    p(f"| final cost | {k['final_cost']:.2f} | {k['reference']['final_cost']:.2f} | |")
    p(f"| loop closures kept | {r['inliers']} of {r['candidates']} | {k['reference']['inliers']} | |")
    p(f"| time | {k['compute_time_s']:.2f} s compute | {k['reference']['time_s']:.2f} s |"
      " |")
    p(f"| distributed / centralized compute | {k['compute_ratio']:.2f}x | 1x | paper: 40-180x |")
    p(f"| bytes exchanged | {mb(k['bytes']):.1f} MB ({k['messages']} messages) | - | |")
    p("")
    p("Both back-ends start from the same estimate: the centralized robust initialization"
      " aligns the robots exactly as stage 1 does (consensus of frame candidates, in waves), and"
      " both hold the loop closures outside the drift gate at weight 0 until mu >= 1.")
    kn = load("kimera-nochordal.json")
    if kn:
        p("The centralized GNC can also step to the weighted chordal relaxation at each GNC"
          " iteration (`gnc.chordal_each_step`, taken only when it lowers the weighted cost:"
          " `gnc.chordal_step_must_descend`), which the distributed one cannot do. With and"
          " without those steps (`bench/dpgo/nochordal.yaml`):")
        p("")
        p(f"`{cmd('kimera-nochordal')}`")
        p("")
        p("| centralized reference | loop closures kept | TLS objective | RMSE distributed to it |"
          " identical decisions | reference time |")
        p("|---|---|---|---|---|---|")
        for name, j in (("default (chordal steps)", k), ("no chordal steps", kn)):
            ref = j["reference"]
            p(f"| {name} | {ref['inliers']} | {ref.get('final_robust_cost', float('nan')):.1f} |"
              f" {j['rmse_to_reference_m']:.3g} m | {100 * j['decision_agreement']:.2f}% |"
              f" {ref['time_s']:.2f} s |")
        p("")
        p("TLS objective: 0.5 sum of min(r2, c2) over loop closures plus the odometry terms, what"
          " GNC-TLS minimises (lower is better).")
        p("")

# 2. Hang.
h = load("hang.json")
if h:
    p("### A robot hangs mid-round (Kimera tunnels)")
    p("")
    p(f"`{cmd('hang')}`")
    p("")
    p("Messages take 20 ms. Robot 3 stops computing and answering a third into the main round"
      " (timed by the same run without the hang) and comes back 20 s after that round ended."
      " Rounds, in the order they ended:")
    p("")
    p("| leader | members | start [s] | end [s] | iterations | stop reason | inliers |")
    p("|---|---|---|---|---|---|---|")
    for x in h["rounds"]:
        p(f"| {x['leader']} | {' '.join(map(str, x['members']))} | {x['start_s']:.1f} |"
          f" {x['end_s']:.1f} | {x['iterations']} | {x['stop_reason']} | {x['inliers']} |")
    if k:
        p("")
        p(f"Final cost with the hang {h['final_cost']:.2f} (without: {k['final_cost']:.2f});"
          f" the rounds above took {sum(x['iterations'] for x in h['rounds'])} iterations.")
    p("")

# 3. Splits.
dpgo_its = {"sphere2500": 75, "parking-garage": 12, "smallGrid3D": 27}
for prefix, title, note in (
        ("chordal", "from a chordal start (as mit-acl/dpgo, whose initialization is a distributed"
         " chordal relaxation; here the centralized one)",
         "All robots start at the chordal initialization of the split graph (`--init global"
         " --start chordal`); the distributed solver then iterates. Stopping criteria from"
         " `bench/dpgo/tight.yaml` (tighter than the paper's eps_g = 0.1), so that the curves run"
         " below 1e-3."),
        ("split", "fully distributed (each robot starts in its own odometry frame)",
         "Each robot starts from its own odometry in its own frame; stage 1 (robust frame"
         " initialization) aligns robots as their neighbours join, so the team goes through several"
         " rounds; iterations are summed over all rounds. Same stopping criteria.")):
    rows, curves = [], {}
    for g in ("sphere2500", "parking-garage", "smallGrid3D"):
        s = load(f"{prefix}-{g}.json")
        if not s:
            continue
        f_ref = s["reference"]["final_cost"]
        hit, curve = its_to(s, f_ref)
        curves[g] = curve
        if s["final_cost"] < f_ref * (1.0 - 1e-3):
            hit = "n/a: cost below f_c, so not every robot is in the solve (stage 1 failed)"
        rows.append(f"| {g} | {s['poses']} | {hit if hit is not None else 'not reached'} |"
                    f" {dpgo_its[g]} | {sum(x['iterations'] for x in s['rounds'])} ({len(s['rounds'])} rounds) |"
                    f" {s['final_cost']:.4f} | {f_ref:.4f} | {s.get('rmse_to_reference_m', float('nan')):.4f} |"
                    f" {s['compute_time_s']:.2f} | {s['reference']['time_s']:.2f} | {s['compute_ratio']:.2f}x |"
                    f" {mb(s['bytes']):.1f} |")
    if not rows:
        continue
    p(f"### Benchmark graphs split over 5 robots, no outliers: {title}")
    p("")
    for g in curves:
        p(f"`{cmd(prefix + '-' + g)}`  ")
    p("")
    p(note + " f_c is the centralized solve (chordal + LM) of the same split graph, in the same run.")
    p("")
    p("| graph | poses | iterations to (f - f_c)/f_c < 1e-3 | mit-acl/dpgo | iterations to stop |"
      " final cost | f_c | RMSE to central [m] | compute [s] | centralized [s] | ratio | MB |")
    p("|---|---|---|---|---|---|---|---|---|---|---|---|")
    out.extend(rows)
    p("")
    p("Relative suboptimality (f - f_c) / f_c after each iteration:")
    p("")
    n = max(len(c) for c in curves.values())
    p("| iteration | " + " | ".join(curves) + " |")
    p("|---" * (len(curves) + 1) + "|")
    for i in range(min(n, 60)):
        cells = [f"{c[i][1]:.2e}" if i < len(c) else "" for c in curves.values()]
        p(f"| {i} | " + " | ".join(cells) + " |")
    p("")

# 3b. Splits at the paper's stopping criteria: compute against the centralized solve.
rows = []
for g in ("sphere2500", "parking-garage", "smallGrid3D"):
    s = load(f"default-{g}.json")
    if not s:
        continue
    f_ref = s["reference"]["final_cost"]
    rows.append(f"| {g} | {sum(x['iterations'] for x in s['rounds'])} |"
                f" {(s['final_cost'] - f_ref) / f_ref:.1e} | {s['compute_time_s']:.2f} |"
                f" {s['reference']['time_s']:.2f} | {s['compute_ratio']:.2f}x | {mb(s['bytes']):.1f} |")
if rows:
    p("### The same splits from a chordal start, at the default stopping criteria (eps_g = 0.1)")
    p("")
    for g in ("sphere2500", "parking-garage", "smallGrid3D"):
        if load(f"default-{g}.json"):
            p(f"`{cmd('default-' + g)}`  ")
    p("")
    p("| graph | iterations | (f - f_c) / f_c at the stop | compute [s] | centralized [s] | ratio |"
      " MB |")
    p("|---|---|---|---|---|---|---|")
    out.extend(rows)
    p("")
    p("mit-acl/dpgo, measured on this machine: 16 s of compute for sphere2500 against 0.6 s"
      " centralized (27x).")
    p("")

# 4. Simulated missions.
sims = [(pname, load(f"sim-{pname}.json"), load(f"sim-{pname}.sim.json"))
        for pname in ("tunnels", "outdoor")]
sims = [x for x in sims if x[1]]
if sims:
    p("### Simulated paper-size missions, 8 robots")
    p("")
    for pname, _, _ in sims:
        p(f"`{BIN} simulate --preset {pname} --robots 8 --seed 1 -o $W/sim-{pname}`, then  ")
        p(f"`{cmd('sim-' + pname)}`  ")
    p("")
    p("| preset | poses | loop closures (inliers) | ATE distributed | ATE centralized | ratio |"
      " median iterations per round | rounds | compute [s] | centralized [s] | MB |")
    p("|---|---|---|---|---|---|---|---|---|---|---|")
    for pname, j, sim in sims:
        its = [x["iterations"] for x in j["rounds"]]
        ca = j["reference"].get("ate_m")
        ratio = f"{j['ate_m'] / ca:.3f}" if ca else "-"
        p(f"| {pname} | {j['poses']} | {sim['loop_closures']} ({100 * sim['inlier_fraction']:.1f}%) |"
          f" {j['ate_m']:.3f} m | {ca:.3f} m | {ratio} | {statistics.median(its):.0f} |"
          f" {len(its)} | {j['compute_time_s']:.1f} | {j['reference']['time_s']:.1f} |"
          f" {mb(j['bytes']):.1f} |")
    p("")
    p("Paper (Table I): median iterations per round 344-698; distributed ATE up to 32% worse"
      " than centralized.")
    p("")

# 5. Scale.
s32 = load("sim-32.json")
if s32:
    t, mem = wall_mem("sim32")
    its = [x["iterations"] for x in s32["rounds"]]
    p("### Scale: 32 robots, one process")
    p("")
    p(f"`{BIN} simulate --preset hybrid --robots 32 --path-length 650 --seed 1 -o $W/sim-32`, then  ")
    p(f"`{cmd('sim32')}`")
    p("")
    p("| robots | poses | edges | rounds | median iterations | wall time [s] | compute [s] |"
      " peak memory [MB] | ATE [m] | MB exchanged |")
    p("|---|---|---|---|---|---|---|---|---|---|")
    p(f"| {s32['robots']} | {s32['poses']} | {s32['edges']} | {len(its)} |"
      f" {statistics.median(its):.0f} | {t:.1f} | {s32['compute_time_s']:.1f} | {mem:.0f} |"
      f" {s32['ate_m']:.3f} | {mb(s32['bytes']):.1f} |")
    p("")

print("\n".join(out))
