#!/usr/bin/python3
"""Collect `chorus run` folders made by several sweeps into one sweep folder, for tables.py.

When a preset's cells were measured in separate `chorus sweep` calls (say Full and Random in one
session, Distance and Base in another), this writes OUT/sweep.json in the format `chorus sweep`
writes (groups of scenario / variant with mean, sample std and count of every metric over the
runs, and the runs' names) from the runs' own summary.json files, and links OUT/runs/NAME to each
run folder. Runs are named SCENARIO_VARIANT_seedN (as `chorus sweep` names them); a name given
twice is an error.

Usage: collect.py OUT METRICS RUN_DIR...   (METRICS: comma-separated summary.json paths)
"""
import json
import math
import os
import re
import sys

SCENARIOS = ["full", "random", "distance", "base"]


def value(summary, path):
    v = summary
    for key in path.split("."):
        if not isinstance(v, dict) or key not in v:
            return None
        v = v[key]
    return v if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def stats(xs):
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    if not xs:
        return {"mean": None, "n": 0, "std": None}
    mean = sum(xs) / len(xs)
    std = math.sqrt(sum((x - mean) ** 2 for x in xs) / (len(xs) - 1)) if len(xs) > 1 else 0.0
    return {"mean": mean, "n": len(xs), "std": std}


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    out, metrics, dirs = sys.argv[1], sys.argv[2].split(","), sys.argv[3:]
    runs, summaries = [], {}
    for d in dirs:
        name = os.path.basename(os.path.normpath(d))
        m = re.fullmatch(r"([a-z]+)_([A-Za-z0-9.-]+)_seed(\d+)", name)
        if not m or m.group(1) not in SCENARIOS:
            sys.exit(f"collect: {d}: not a run folder named SCENARIO_VARIANT_seedN")
        if name in summaries:
            sys.exit(f"collect: {name} given twice")
        path = os.path.join(d, "summary.json")
        try:
            with open(path) as f:
                summaries[name] = json.load(f)
        except (OSError, ValueError) as e:
            sys.exit(f"collect: {path}: {e}")
        runs.append({"name": name, "ok": True, "scenario": m.group(1), "seed": int(m.group(3)),
                     "variant": m.group(2), "dir": os.path.abspath(d)})
    runs.sort(key=lambda r: (SCENARIOS.index(r["scenario"]), r["variant"], r["seed"]))
    groups = []
    for sc in SCENARIOS:
        for variant in sorted({r["variant"] for r in runs if r["scenario"] == sc}):
            names = [r["name"] for r in runs if r["scenario"] == sc and r["variant"] == variant]
            groups.append({"group": f"{sc} / {variant}",
                           "metrics": {k: stats([value(summaries[n], k) for n in names])
                                       for k in metrics}})
    os.makedirs(os.path.join(out, "runs"), exist_ok=True)
    for r in runs:
        link = os.path.join(out, "runs", r["name"])
        if os.path.islink(link):
            os.remove(link)
        os.symlink(r.pop("dir"), link)
    with open(os.path.join(out, "sweep.json"), "w") as f:
        json.dump({"groups": groups, "metrics": metrics, "runs": runs}, f, indent=2)
    print(f"collect: {len(runs)} runs in {len(groups)} groups -> {out}/sweep.json")


if __name__ == "__main__":
    main()
