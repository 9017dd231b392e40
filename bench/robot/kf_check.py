#!/usr/bin/python3
"""Checks the outputs of a team of `chorus robot` processes on a KEYFRAME mission.

kf_check.py MISSION_DIR WORK_DIR OUT_DIR...  -> JSON on stdout:
  pairs: for every pair of robots, the inter-robot loop closures in each robot's keyframe-level
         graph (graph_keyframes.g2o) and coarse graph (graph.g2o): how many, whether both robots
         hold the same set, and how many edges appear more than once;
  all_once: every inter-robot loop closure in both robots' graphs exactly once (both levels);
  loop_closures: distinct keyframe-level loop closures of the team (intra + inter).
Also writes, for `chorus eval WORK/est WORK/gt --loops WORK/loops.g2o`:
  WORK_DIR/loops.g2o   the union of the robots' keyframe-level graphs (each edge once),
  WORK_DIR/gt/robotK.tum  = MISSION_DIR/robotK/gt_keyframes.tum,
  WORK_DIR/est/robotK.tum = OUT_DIR/trajectory.tum (the recovered keyframe trajectory).
"""
import collections, json, os, shutil, sys


def read_g2o(path):
    vertices, edges = {}, []
    with open(path) as f:
        for line in f:
            p = line.split()
            if not p:
                continue
            if p[0] == 'VERTEX_SE3:QUAT':
                vertices[int(p[1])] = line
            elif p[0] == 'EDGE_SE3:QUAT':
                edges.append(((int(p[1]), int(p[2]), round(float(p[3]), 6)), line))
    return vertices, edges


def robot(key):
    c = chr(key >> 56)
    return ord(c) - ord('a') if c.islower() else 26 + ord(c) - ord('A')


def index(key):
    return key & ((1 << 56) - 1)


def is_odometry(e):
    a, b, _ = e
    return robot(a) == robot(b) and index(b) == index(a) + 1


def main():
    mission, work, outs = sys.argv[1], sys.argv[2], sys.argv[3:]
    n = len(outs)
    kf = [read_g2o(os.path.join(o, 'graph_keyframes.g2o')) for o in outs]
    coarse = [read_g2o(os.path.join(o, 'graph.g2o')) for o in outs]
    pairs, all_once = [], True
    for a in range(n):
        for b in range(a + 1, n):
            row = {'robots': [a, b]}
            for level, graphs in (('keyframe', kf), ('coarse', coarse)):
                have = [collections.Counter(e for e, _ in graphs[r][1]
                                            if {robot(e[0]), robot(e[1])} == {a, b})
                        for r in (a, b)]
                same = have[0] == have[1]
                dup = sum(1 for h in have for c in h.values() if c > 1)
                row[level] = {'count_a': sum(have[0].values()), 'count_b': sum(have[1].values()),
                              'same_set': same, 'duplicated': dup}
                all_once = all_once and same and dup == 0
            pairs.append(row)
    # Union keyframe-level graph: own vertices first (recovered estimate), each edge once.
    vertices, edges = {}, {}
    for r, (v, e) in enumerate(kf):
        for k, line in v.items():
            if robot(k) == r:
                vertices[k] = line
    for v, e in kf:
        for k, line in v.items():
            vertices.setdefault(k, line)
        for key, line in e:
            edges.setdefault(key, line)
    os.makedirs(work, exist_ok=True)
    with open(os.path.join(work, 'loops.g2o'), 'w') as f:
        for k in sorted(vertices):
            f.write(vertices[k])
        for key in sorted(edges):
            f.write(edges[key])
    loops = [e for e in edges if not is_odometry(e)]
    for sub in ('gt', 'est'):
        os.makedirs(os.path.join(work, sub), exist_ok=True)
    for r, o in enumerate(outs):
        shutil.copy(os.path.join(mission, f'robot{r}', 'gt_keyframes.tum'),
                    os.path.join(work, 'gt', f'robot{r}.tum'))
        shutil.copy(os.path.join(o, 'trajectory.tum'), os.path.join(work, 'est', f'robot{r}.tum'))
    print(json.dumps({'pairs': pairs, 'all_once': all_once, 'loop_closures': len(loops),
                      'inter_robot_loop_closures': sum(robot(a) != robot(b) for a, b, _ in loops)}))


main()
