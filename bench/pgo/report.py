#!/usr/bin/python3
"""Formats bench/pgo/run's raw JSON lines as the markdown section docs/benchmarks/pgo.md."""
import json
import statistics
import sys

raw, date, load_start, load_end, repeats, ncpu = sys.argv[1:7]
rows = [json.loads(line) for line in open(raw) if line.strip()]


def section(name):
    return [r for r in rows if r["section"] == name]


def name_of(path):
    return path.rstrip("/").split("/")[-1]


def fmt(x, digits=4):
    return f"{x:.{digits}g}"


# Reference figures quoted in issue 2 (GTSAM on this machine); not measured here.
GTSAM_LM_S = {"sphere2500": 0.62, "parking-garage": 0.23, "smallGrid3D": 0.035}
GTSAM_GNC_S = {"sphere2500": 8.5}

out = []
p = out.append
p("## Centralized PGO (`bench/pgo`)")
p("")
p(f"Produced by `bench/pgo/run docs/benchmarks/pgo.md` on {date}; {ncpu} cores shared with other")
p(f"developers' builds (load average {load_start} at the start, {load_end} at the end), so")
p("wall-clock times are inflated; the CPU time of the solving process is given next to them.")
p("Times are of `SolvePoseGraph` in-process (`build/bench/pgo_bench`, file parsing excluded),")
p("initialization included; medians over the stated repeats. Costs are")
p("0.5 * sum w r^T Omega r. Raw results: `build/bench/pgo/raw.jsonl`.")
p("")

# --- every dataset
p("### Every dataset solves")
p("")
p("Command: `build/bench/pgo_bench solve FILE --robust none|tls --repeats 3` (chordal")
p("initialization; `tls` = GNC-TLS with the default noise bound, chi-square 0.99).")
p("")
p("| graph | poses | edges | 2D | robust | initial cost | final cost | LM its | GNC its | "
  "inliers / loop closures | time [s] | CPU [s] | stop |")
p("| --- | ---: | ---: | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |")
for r in section("all"):
    j = r["result"]
    p(f"| {name_of(j['graph'])} | {j['poses']} | {j['edges']} | {'yes' if j['planar'] else 'no'} | "
      f"{j['robust']} | {fmt(j['initial_cost'])} | {fmt(j['final_cost'], 7)} | "
      f"{j['lm_iterations']} | {j['gnc_iterations']} | {j['inliers']} / {j['candidates']} | "
      f"{j['time_s']:.3f} | {j['cpu_time_s']:.3f} | {j['stop_reason']} |")
p("")
p("CSAIL, manhattan and kitti_00 have no vertices (initial guess by chaining odometry before")
p("the chordal initialization); intel, MIT, M3500, CSAIL, manhattan, kitti_00 and the ring are")
p("2D and are solved on planar SE(3) (x, y, yaw). Without robust estimation the input weights")
p("are used (all 1 here).")
p("")

# --- optimum
p("### Chordal + LM reaches the global optimum")
p("")
p("Command: `build/bench/pgo_bench optimum FILE --independent file|odometry`. The independent")
p("solve starts from the file's own initial guess (or from composing odometry), uses Ceres'")
p("default trust region (1e4) and tolerances of 1e-15; the chordal solve uses the defaults")
p("(function tolerance 1e-6) and, in the last columns, the same tight tolerances. Differences are")
p("the largest over all poses after SE(3) alignment.")
p("")
p("| graph | independent start | its | cost | chordal+LM its | cost | max dt [m] | max dR [rad] "
  "| tight: max dt [m] | tight: max dR [rad] |")
p("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
for r in section("optimum"):
    j = r["result"]
    a, b = j["chordal"], j["independent"]
    p(f"| {name_of(j['graph'])} | {b['init']} | {b['lm_iterations']} | {b['final_cost']:.9g} | "
      f"{a['lm_iterations']} | {a['final_cost']:.9g} | {j['max_translation_diff_m']:.1e} | "
      f"{j['max_rotation_diff_rad']:.1e} | {j['tight_max_translation_diff_m']:.1e} | "
      f"{j['tight_max_rotation_diff_rad']:.1e} |")
p("")

# --- speed
p("### Speed against GTSAM")
p("")
p(f"Command: `build/bench/pgo_bench solve FILE --robust none|tls --init chordal|file "
  f"--repeats {repeats}`. GTSAM figures are the ones quoted in issue 2 (GTSAM's LM from the")
p("files' initial guesses, and its GNC-TLS), not re-measured here: GTSAM is not installed.")
p("")
p("| graph | GTSAM LM [s] | Chorus chordal+LM: time [s] | CPU [s] | of which init [s] | LM its | "
  "Chorus LM from file's guess: time [s] | CPU [s] | LM its | Chorus GNC-TLS: time [s] | CPU [s] "
  "| loop closures kept | GTSAM GNC-TLS |")
p("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |")
speed = {}
for r in section("speed"):
    j = r["result"]
    speed[(name_of(j["graph"]).replace(".g2o", ""), j["robust"], j["init"])] = j
for g in ["sphere2500", "parking-garage", "smallGrid3D"]:
    a = speed.get((g, "none", "chordal"))
    b = speed.get((g, "none", "file"))
    c = speed.get((g, "tls", "chordal"))
    if not (a and b and c):
        continue
    gnc = {"sphere2500": "8.5 s", "smallGrid3D": "rejected 4 inliers"}.get(g, "")
    p(f"| {g} | {GTSAM_LM_S[g]} | {a['time_s']:.3f} | {a['cpu_time_s']:.3f} | "
      f"{a['init_time_s']:.3f} | {a['lm_iterations']} | {b['time_s']:.3f} | {b['cpu_time_s']:.3f} | "
      f"{b['lm_iterations']} | {c['time_s']:.3f} | {c['cpu_time_s']:.3f} | "
      f"{c['inliers']} / {c['candidates']} | {gnc} |")
p("")
p("Why it is fast: chordal initialization lands close to the optimum and LM starts with a large")
p("trust region (nearly Gauss-Newton), so sphere2500 and parking-garage converge in 2 steps (3 LM")
p("iterations counted, the last one confirming convergence) instead of 8-18 with Ceres' default")
p("trust region; GNC first checks the least-squares solution and stops when every residual is")
p("within the noise bound, which is the case for these outlier-free graphs.")
p("")

# --- vertigo
p("### Vertigo ring with random outliers (GNC-TLS)")
p("")
p("Command: `build/bench/pgo_bench vertigo ../shared/data/pgo/vertigo-ring --fraction F --seed S "
  "--robust tls`,")
p("seeds 1-10. Outliers are injected into `originalDataset/ring.g2o` by `InjectOutliers`")
p("(mode random; F is the fraction of the resulting loop closures). Precision and recall are of")
p("the accepted loop closures against the injection; ATE is the RMSE of positions after SE(3)")
p("alignment to `groundTruth/poses.txt`, as a ratio to the outlier-free least-squares solve")
p("(ATE of that solve: see the first row). A run passes when precision and recall are >= 0.98")
p("and the ATE ratio <= 1.05.")
p("")
p("| outliers | loop closures (injected) | runs passing | precision min / median | "
  "recall min / median | ATE ratio median / max | time [s] median |")
p("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
ver = section("vertigo")
fails = []
by_fr = {}
for r in ver:
    by_fr.setdefault(r["result"]["fraction"], []).append(r["result"])
for fr in sorted(by_fr):
    js = by_fr[fr]
    ok = [j for j in js if j["precision"] >= 0.98 and j["recall"] >= 0.98 and j["ate_ratio"] <= 1.05]
    fails += [j for j in js if j not in ok]
    pr = [j["precision"] for j in js]
    rc = [j["recall"] for j in js]
    at = [j["ate_ratio"] for j in js]
    p(f"| {int(round(fr * 100))}% | {js[0]['loop_closures']} ({js[0]['injected']}) | "
      f"{len(ok)} / {len(js)} | {min(pr):.3f} / {statistics.median(pr):.3f} | "
      f"{min(rc):.3f} / {statistics.median(rc):.3f} | {statistics.median(at):.3f} / {max(at):.2f} | "
      f"{statistics.median([j['time_s'] for j in js]):.2f} |")
if ver:
    p("")
    p(f"ATE of the outlier-free solve: {ver[0]['result']['ate_clean_m']:.3f} m.")
if fails:
    p("")
    p("Runs that do not pass, and why. `TLS objective` is 0.5 sum_odometry r2 + 0.5 sum_loops")
    p("min(r2, c2) of the corrupted graph at the solution found and at the outlier-free solution:")
    p("where the first is not larger, the truncated-least-squares objective itself prefers the")
    p("solution found (the accepted outlier is one the ring's long odometry chain can absorb by")
    p("bending for less than c2 / 2), so no TLS solver with this noise bound would reject it.")
    p("")
    p("| outliers | seed | precision | recall | ATE ratio | accepted outliers (r2 at the "
      "outlier-free solution) | TLS objective found / outlier-free |")
    p("| --- | ---: | ---: | ---: | ---: | --- | --- |")
    for j in fails:
        acc = ", ".join(f"{e['from']}-{e['to']} ({e['r2_at_clean_solution']:.0f})"
                        for e in j["accepted_outlier_edges"]) or "-"
        p(f"| {int(round(j['fraction'] * 100))}% | {j['seed']} | {j['precision']:.3f} | "
          f"{j['recall']:.3f} | {j['ate_ratio']:.2f} | {acc} | "
          f"{j['tls_objective_found']:.2f} / {j['tls_objective_clean']:.2f} |")
p("")

# --- newcollege
p("### newcollege_short: the appended false loops")
p("")
nc = section("newcollege")
if nc:
    j0 = nc[0]["result"]
    app = j0["appended_r2_without_appended"]
    p("Reading the file: 633 poses (VERTEX lines 1-633), 632 odometry edges (lines 634-1265), 32")
    p("loop closures sorted by their later pose (lines 1266-1297), then 30 more loop closures")
    p(f"(lines 1298-1327, measurement indices {app[0]['index']}-{app[-1]['index']}) that restart the order:")
    p(", ".join(f"{e['from']}-{e['to']}" for e in app) + ".")
    p("Solving the graph without them, the 32 loop closures fit with r^T Omega r at most "
      f"{j0['max_loop_r2_without_appended']:.1e}, while the appended ones have r^T Omega r from "
      f"{min(e['r2'] for e in app):.2f} to {max(e['r2'] for e in app):.0f}: they are the false loops.")
    p("The file's information (10 on translation, 100 on rotation: 0.32 m, 5.7 deg) is nominal: ")
    p(f"{sum(1 for e in app if e['r2'] <= 16.81)} of the 30 false loops are within the default")
    p("chi-square bound (c2 = 16.8) even of the solution that excludes them, so TLS with that bound")
    p("accepts them correctly by its own objective. A bound set from the data (the true loops fit")
    p("to 1e-10) rejects all of them:")
    p("")
    p("Command: `build/bench/pgo_bench appended ../shared/data/pgo/newcollege-short/newcollege_short.g2o "
      "--appended 30 --robust tls [--noise-bound-chi2 C2]`")
    p("(the same as `chorus optimize FILE --noise-bound-chi2 C2 --json J`).")
    p("")
    p("| noise bound c2 | true loops kept (of 32) | false loops rejected (of 30) | GNC its | time [s] |")
    p("| ---: | ---: | ---: | ---: | ---: |")
    for r in nc:
        j = r["result"]
        rejected_false = len(j["rejected_appended"])
        kept_true = 32 - len(j["rejected_other"])
        p(f"| {j['noise_bound_chi2']:.3g} | {kept_true} | {rejected_false} | {j['gnc_iterations']} | "
          f"{j['time_s']:.2f} |")
    p("")

# --- tunnels
p("### Kimera-Multi tunnels, 8 robots, solved centrally (GNC-TLS)")
p("")
tun = section("tunnels")
if tun:
    t = tun[0]
    j = t["result"]
    out_edges = j["outlier_edges"]
    inter_out = sum(1 for e in out_edges if e["from"][0] != e["to"][0])
    p("The reference solution for the distributed back-end, reproducible with")
    p("")
    p("```")
    p(t["command"])
    p("```")
    p("")
    p("(solved graph `tunnels_reference.g2o` with gtsam Symbol keys, per-robot TUM trajectories and")
    p(f"the JSON summary, in `build/bench/pgo/`; a second run gave an identical g2o file: "
      f"{t['rerun_identical']}).")
    p("")
    p("| poses | edges | odometry | loop closures | inliers | rejected (inter-robot) | GNC its | "
      "LM its | time [s] | stop |")
    p("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |")
    p(f"| {j['poses']} | {j['edges']} | {j['known_inliers']} | {j['candidates']} | {j['inliers']} | "
      f"{j['outliers']} ({inter_out}) | {j['gnc_iterations']} | {j['lm_iterations']} | "
      f"{j['time_s']:.1f} | {j['stop_reason']} |")
    sweep = section("tunnels_sweep")
    if sweep:
        p("")
        p("The inlier set depends on the noise bound (the residuals of this graph's loop closures")
        p("form a continuum); the reference uses the default 0.99:")
        p("")
        p("| noise bound (chi-square, 6 dof) | c2 | inliers | time [s] |")
        p("| --- | ---: | ---: | ---: |")
        p(f"| 0.99 | {j['noise_bound_chi2']:.2f} | {j['inliers']} | {j['time_s']:.1f} |")
        for r in sweep:
            s = r["result"]
            prob = r["command"].split("--noise-bound ")[1].split()[0]
            p(f"| {prob} | {s['noise_bound_chi2']:.2f} | {s['inliers']} | {s['time_s']:.1f} |")
    inits = section("tunnels_init")
    if inits:
        p("")
        p("By initialization (the TLS objective 0.5 sum min(r^T Omega r, c2) over the loop closures")
        p("plus the odometry cost is what GNC-TLS minimises; lower is better):")
        p("")
        p("| init | inliers | inlier cost | TLS objective | GNC its | time [s] |")
        p("| --- | ---: | ---: | ---: | ---: | ---: |")
        for r in inits:
            s = r["result"]
            p(f"| {s['init']} | {s['inliers']} | {s['final_cost']:.1f} | "
              f"{s['final_robust_cost']:.1f} | {s['gnc_iterations']} | {s['time_s']:.1f} |")
p("")

# --- simulated missions
mis = section("mission")
if mis:
    p("### Simulated multi-robot missions (GNC-TLS, scored against ground truth)")
    p("")
    p("Missions from `chorus simulate --preset P --robots N --seed S -o DIR` (each robot's poses")
    p("in its own odometry frame), solved by `build/bench/pgo_mission --mission DIR --init I`")
    p("(the solver in-process, default options otherwise). Loop closures are classified against")
    p("ground truth with the paper's rule (10 cm, 10 deg), as `chorus eval --loops --rejected`")
    p("does; P/R = precision/recall of the accepted loop closures (all, and inter-robot only).")
    p("ATE: RMSE after SE(3) alignment by pose id; clean = the same graph with only the true")
    p("inlier loop closures, solved without robust kernel. One run each (deterministic).")
    p("")
    p("| preset | robots | seed | loop closures (true inliers) | init | P / R all | "
      "P / R inter-robot | ATE [m] | clean ATE [m] | ratio | GNC its | time [s] |")
    p("| --- | ---: | ---: | ---: | --- | --- | --- | ---: | ---: | ---: | ---: | ---: |")
    for r in mis:
        j = r["result"]
        name = name_of(j["mission"]).split("-")
        a, i = j["all"], j["inter"]
        p(f"| {name[1]} | {name[2]} | {name[3]} | {j['loop_closures']} ({j['true_inliers']}) | "
          f"{j['init']} | {a['precision']:.3f} / {a['recall']:.3f} | "
          f"{i['precision']:.3f} / {i['recall']:.3f} | {j['ate_m']:.3f} | "
          f"{j['ate_clean_m']:.3f} | {j['ate_ratio']:.3f} | {j['gnc_iterations']} | "
          f"{j['time_s']:.1f} |")
    p("")
    p("Command of each row: `" + mis[0]["command"] + "` (with that row's mission and init).")
    p("")
print("\n".join(out))
