#!/usr/bin/python3
"""Checks the graph.g2o files of a team of `chorus robot` processes against their mission.

check.py MISSION_DIR REFERENCE_G2O OUT_DIR...  -> JSON on stdout:
  pairs: for every pair of robots, the inter-robot loop closures of the mission and how many of
         them each robot's graph holds exactly once / more than once / not at all;
  max_diff_m, mean_diff_m: distance of every robot's own poses to the reference estimate.
"""
import collections, json, math, sys

def read_g2o(path):
    vertices, edges = {}, []
    with open(path) as f:
        for line in f:
            p = line.split()
            if not p:
                continue
            if p[0] == 'VERTEX_SE3:QUAT':
                vertices[int(p[1])] = tuple(float(x) for x in p[2:5])
            elif p[0] == 'EDGE_SE3:QUAT':
                edges.append((int(p[1]), int(p[2]), round(float(p[3]), 6)))
    return vertices, edges

def robot(key):
    c = chr(key >> 56)
    return ord(c) - ord('a') if c.islower() else 26 + ord(c) - ord('A')

def main():
    mission, reference, outs = sys.argv[1], sys.argv[2], sys.argv[3:]
    _, medges = read_g2o(mission + '/graph.g2o')
    ref, _ = read_g2o(reference)
    graphs = [read_g2o(o + '/graph.g2o') for o in outs]
    pairs = []
    n = len(outs)
    for a in range(n):
        for b in range(a + 1, n):
            want = collections.Counter(e for e in medges if {robot(e[0]), robot(e[1])} == {a, b})
            row = {'robots': [a, b], 'mission': sum(want.values())}
            for r in (a, b):
                have = collections.Counter(e for e in graphs[r][1]
                                           if {robot(e[0]), robot(e[1])} == {a, b})
                row[f'robot{r}_once'] = sum(min(have[e], c) for e, c in want.items()
                                            if have[e] == c)
                row[f'robot{r}_duplicated'] = sum(1 for e, c in have.items() if c > want.get(e, 0))
                row[f'robot{r}_missing'] = sum(1 for e, c in want.items() if have[e] < c)
            pairs.append(row)
    diffs = []
    for r, (vertices, _) in enumerate(graphs):
        for k, p in vertices.items():
            if robot(k) == r and k in ref:
                diffs.append(math.dist(p, ref[k]))
    print(json.dumps({'pairs': pairs, 'max_diff_m': max(diffs) if diffs else None,
                      'mean_diff_m': sum(diffs) / len(diffs) if diffs else None,
                      'poses_compared': len(diffs)}))

main()
