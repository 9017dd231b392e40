#!/usr/bin/python3
"""Plots of a `chorus run` folder (called by `chorus run` and `chorus report DIR`).

Reads DIR/summary.json (eval::RunReport as JSON) and DIR/trajectories/{gt,dist,cent}/robot<K>.tum,
writes into DIR/plots/:
  trajectories.png    per robot: ground truth, Dist and Cent (x-y, SE(3)-aligned to the truth)
  ate_over_time.png   ATE of Dist and Cent over mission time; dashed while only some robots are
                      in the global frame (the paper's Fig. 6); vertical line: mission end
  loop_closures.png   distinct loop closures over mission time
  bandwidth.png       bytes/s per directed link over mission time
Exit status 3 (with a one-line reason) when matplotlib is missing; 1 on a broken input.
Usage: scripts/plot_run.py DIR
"""
import json
import math
import os
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
except ImportError as e:  # the report then says so and keeps its tables
    print(f"plot_run.py: matplotlib/numpy not available ({e}); apt-get install python3-matplotlib")
    sys.exit(3)


def read_tum(path):
    rows = []
    with open(path) as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            v = line.split()
            if len(v) != 8:
                raise ValueError(f"{path}:{n}: expected 8 numbers")
            rows.append([float(x) for x in v])
    return np.array(rows).reshape(-1, 8)


def align_se3(est, ref):
    """Umeyama SE(3): R, t with ref ~ R est + t (both Nx3)."""
    if len(est) < 3:
        return np.eye(3), np.zeros(3)
    me, mr = est.mean(0), ref.mean(0)
    cov = (ref - mr).T @ (est - me) / len(est)
    u, _, vt = np.linalg.svd(cov)
    s = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s[2, 2] = -1
    r = u @ s @ vt
    return r, mr - r @ me


def pairs(est, gt):
    """Positions of est and gt at common timestamps (1 ms)."""
    index = {round(t * 1000): i for i, t in enumerate(gt[:, 0])}
    e, g = [], []
    for row in est:
        k = round(row[0] * 1000)
        if k in index:
            e.append(row[1:4])
            g.append(gt[index[k], 1:4])
    return np.array(e).reshape(-1, 3), np.array(g).reshape(-1, 3)


def load_team(d, robots):
    out = {}
    for k in robots:
        p = os.path.join(d, f"robot{k}.tum")
        if os.path.exists(p):
            out[k] = read_tum(p)
    return out


def plot_trajectories(run, summary, plots):
    n = int(summary["settings"].get("robots", "0"))
    robots = list(range(n))
    gt = load_team(os.path.join(run, "trajectories", "gt"), robots)
    dist = load_team(os.path.join(run, "trajectories", "dist"), robots)
    cent = load_team(os.path.join(run, "trajectories", "cent"), robots)
    in_global = {r["robot"]: r["in_global_frame"] for r in summary.get("robots", [])}
    # One team alignment per system (the robots share one global frame).
    def team_alignment(team, keep):
        e_all, g_all = [], []
        for k, est in team.items():
            if k in gt and keep(k):
                e, g = pairs(est, gt[k])
                e_all.append(e)
                g_all.append(g)
        if not e_all:
            return None
        return align_se3(np.vstack(e_all), np.vstack(g_all))

    a_dist = team_alignment(dist, lambda k: in_global.get(k, False))
    # Cent trajectories have pose-id timestamps; pair them with the truth by row.
    cent_by_row = {}
    for k, est in cent.items():
        if k in gt:
            m = min(len(est), len(gt[k]))
            cent_by_row[k] = (est[:m, 1:4], gt[k][:m, 1:4])
    a_cent = None
    if cent_by_row:
        a_cent = align_se3(np.vstack([e for e, _ in cent_by_row.values()]),
                           np.vstack([g for _, g in cent_by_row.values()]))
    cols = min(4, max(1, n))
    rows = max(1, math.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3.6 * rows), squeeze=False)
    for k in robots:
        ax = axes[k // cols][k % cols]
        if k in gt:
            ax.plot(gt[k][:, 1], gt[k][:, 2], "k-", lw=1.2, label="ground truth")
        if k in dist and a_dist is not None and in_global.get(k, False):
            p = dist[k][:, 1:4] @ a_dist[0].T + a_dist[1]
            ax.plot(p[:, 0], p[:, 1], "-", color="tab:blue", lw=1, label="Dist")
        elif k in dist:
            ax.set_title(f"robot {k} (Dist: not in the global frame)", fontsize=9)
        if k in cent_by_row and a_cent is not None:
            p = cent_by_row[k][0] @ a_cent[0].T + a_cent[1]
            ax.plot(p[:, 0], p[:, 1], "--", color="tab:orange", lw=1, label="Cent")
        if not ax.get_title():
            ax.set_title(f"robot {k}", fontsize=10)
        ax.set_aspect("equal", adjustable="datalim")
        ax.tick_params(labelsize=7)
        if k == 0:
            ax.legend(fontsize=7)
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].axis("off")
    fig.suptitle(f"Trajectories vs ground truth (x-y, m): {summary['title']}", fontsize=11)
    fig.tight_layout()
    fig.savefig(os.path.join(plots, "trajectories.png"), dpi=90)
    plt.close(fig)


def plot_series(ax, series, color, label):
    """Dashed while only some robots are estimated, solid once all are (Fig. 6)."""
    if not series:
        return
    t = [p["t_s"] for p in series]
    a = [p["ate_m"] for p in series]
    full = [p["robots_estimated"] >= p["robots_total"] for p in series]
    first = True
    for i in range(len(series)):
        j = i + 1
        if j < len(series):
            style = "-" if full[i] and full[j] else "--"
            ax.plot(t[i:j + 1], a[i:j + 1], style, color=color, label=label if first else None)
            first = False
    ax.plot(t, a, ".", color=color, ms=3, label=label if first else None)


def plot_ate(summary, plots):
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    plot_series(ax, summary["series"]["dist_ate"], "tab:blue", "Dist")
    plot_series(ax, summary["series"]["cent_ate"], "tab:orange", "Cent")
    ax.axvline(summary["mission_end_s"], color="gray", ls=":", lw=1, label="mission end")
    ax.set_xlabel("mission time (s)")
    ax.set_ylabel("ATE (m)")
    ax.set_title("ATE over time (dashed: only some robots in the global frame)", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(plots, "ate_over_time.png"), dpi=90)
    plt.close(fig)


def plot_loops(summary, plots):
    t = sorted(summary["series"]["loops_t_s"])
    fig, ax = plt.subplots(figsize=(6.5, 3.2))
    ax.step(t, range(1, len(t) + 1), where="post", color="tab:green")
    ax.axvline(summary["mission_end_s"], color="gray", ls=":", lw=1, label="mission end")
    ax.set_xlabel("mission time (s)")
    ax.set_ylabel("loop closures")
    ax.set_title(f"Loop closures over time ({len(t)} distinct)", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(plots, "loop_closures.png"), dpi=90)
    plt.close(fig)


def plot_bandwidth(summary, plots):
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    for s in summary["series"]["bandwidth"]:
        if s["t_s"]:
            ax.plot(s["t_s"], np.array(s["bytes_per_s"]) * 1e-6, lw=0.8,
                    label=f"{s['from']} -> {s['to']}")
    ax.set_xlabel("mission time (s)")
    ax.set_ylabel("MB/s")
    ax.set_title("Bandwidth per directed link (socket bytes sent)", fontsize=10)
    if len(summary["series"]["bandwidth"]) <= 12:
        ax.legend(fontsize=6, ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(plots, "bandwidth.png"), dpi=90)
    plt.close(fig)


def main():
    if len(sys.argv) != 2:
        print("usage: plot_run.py RUN_DIR", file=sys.stderr)
        return 2
    run = sys.argv[1]
    try:
        with open(os.path.join(run, "summary.json")) as f:
            summary = json.load(f)
        for key in ("title", "settings", "mission_end_s", "series"):
            if key not in summary:
                raise ValueError(f"summary.json: missing '{key}'")
        plots = os.path.join(run, "plots")
        os.makedirs(plots, exist_ok=True)
        plot_trajectories(run, summary, plots)
        plot_ate(summary, plots)
        plot_loops(summary, plots)
        plot_bandwidth(summary, plots)
    except (OSError, ValueError, KeyError, TypeError) as e:
        print(f"plot_run.py: {e}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
