#!/usr/bin/python3
"""Markdown of the keyframe-mission runs of bench/robot/run (kf_runs.jsonl from kf_row.py).

kf_report.py KF_RUNS_JSONL REPLAY_SPEED LINK_CAP_BYTES_PER_S LINK_PACE_BYTES_PER_S
"""
import collections, json, statistics, sys

runs = [json.loads(l) for l in open(sys.argv[1])]
speed, cap, pace = sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
groups = collections.OrderedDict()
for r in runs:
    groups.setdefault((r['group'], r['robots'], r['path_m']), []).append(r)
med = lambda rs, k: statistics.median(r[k] for r in rs if r[k] is not None) if any(
    r[k] is not None for r in rs) else float('nan')
out = ['### Keyframe missions (`chorus simulate --keyframes`, real front-end)', '',
       f'Each run: `chorus simulate --keyframes --robots N --path-length L --seed 4 '
       f'--no-kimera-csv` (tunnels preset, keyframes every 0.2 m, aliasing 0.9), then N '
       f'`chorus robot --config robotK.yaml` processes on loopback at replay_speed {speed} '
       '(configs written by `bench/robot/keyframes.sh`, `node: {settle_s: 1.0}` plus the row\'s '
       'extra keys). Loop closures are classified with `chorus eval est gt --loops loops.g2o` '
       '(the 10 cm / 10 degree rule against the ground-truth keyframe poses; loops.g2o = the '
       'union of the robots\' `graph_keyframes.g2o`, each edge once, built by '
       '`bench/robot/kf_check.py`). "Once in both graphs": every inter-robot loop closure is in '
       'both robots\' coarse `graph.g2o` and keyframe-level `graph_keyframes.g2o`, the same set '
       'on both sides, no edge twice. BoW matches = distinct candidate pairs above alpha queued '
       'for verification, summed over robots. Medians over the runs of a row.', '',
       '| case | robots | path m | runs | keyframes | coarse nodes | BoW matches | verified | '
       'loop closures (inter-robot) | inliers (inter-robot) | inlier fraction | once in both '
       'graphs | robots in global frame | wall s | rounds | BoW published / received / '
       'recovered / missing at end | resend requests | restored keyframes / LCs |',
       '| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | :---: | ---: '
       '| ---: | ---: | ---: | ---: | ---: |']
names = {'team': 'full connectivity', 'random': 'Random disconnections + 45% loss',
         'kill': 'robot 1 kill -9 at 4 s wall, restart 1.5 s later',
         'cap_priorities': f'link cap {cap} B/s, priority scheme',
         'cap_equal': f'link cap {cap} B/s, equal priorities',
         'cap_no_frontend': f'link cap {cap} B/s, front-end off',
         'cap_paced': f'link cap {cap} B/s, priority scheme, paced at {pace} B/s'}
for (g, n, p), rs in groups.items():
    restored = (f"{med(rs, 'restored_keyframes'):.0f} / {med(rs, 'restored_lcs'):.0f}"
                if g == 'kill' else '-')
    out.append(
        f"| {names.get(g, g)} | {n} | {p:.0f} | {len(rs)} | {med(rs, 'keyframes'):.0f} | "
        f"{med(rs, 'coarse_nodes'):.0f} | {med(rs, 'bow_matches'):.0f} | {med(rs, 'verified'):.0f} | "
        f"{med(rs, 'loop_closures'):.0f} ({med(rs, 'inter_robot'):.0f}) | "
        f"{med(rs, 'inliers'):.0f} ({med(rs, 'inter_robot_inliers'):.0f}) | "
        f"{med(rs, 'inlier_fraction'):.3f} | {sum(r['all_once'] for r in rs)}/{len(rs)} | "
        f"{min(r['in_global_frame'] for r in rs)}/{n} | {med(rs, 'wall_s'):.1f} | "
        f"{med(rs, 'rounds'):.0f} | {med(rs, 'bow_published'):.0f} / {med(rs, 'bow_received'):.0f} / "
        f"{med(rs, 'bow_recovered'):.0f} / {med(rs, 'bow_missing'):.0f} | "
        f"{med(rs, 'resend_requests'):.0f} | {restored} |")
out += ['', 'Most verified loop closures are outliers: the simulated tunnels repeat their '
        'appearance (aliasing 0.9), and geometric verification accepts the repeated places '
        '(consistent relative poses ~18 m off), as the paper\'s Table I shows for its tunnels.',
        '', '#### Bytes per link per module, link capped below the front-end demand', '',
        f'Two robots; the cap ({cap} B/s on every incoming link, `comms: {{bandwidth_bytes_per_s: '
        f'{cap}}}`) is half of the front-end\'s bytes on the busiest link of the uncapped 2-robot '
        'run divided by its wall time. The senders do not know the cap: the transport paces every '
        'link adaptively (`comms/link_rate.h`: one-way queueing delay from heartbeats, rate cut '
        'to the delivery rate), so the bottleneck queue stays short and the sender\'s priority '
        'queue decides what goes next. The last row configures the pacing instead '
        f'(`link_rate_bytes_per_s: {pace}`, 90% of the cap). Back-end delay = publish -> delivery '
        'of the "backend" topic\'s messages (comms receive statistics, all links, mean weighted by '
        'messages and max). "Equal priorities" = `priorities: {equal: true}` (the back-end at the '
        'keyframe topic\'s priority 1); "front-end off" = `frontend: {intra_robot: false, '
        'inter_robot: false}` (no loop closures, so the back-end has less to do: compare its '
        'bytes). Before adaptive pacing (commit 3ef0ce1) the capped priority-scheme run did not '
        'finish: unreliable BoW frames and the reliable streams kept the 512 kB bottleneck queue '
        'full, RTTs reached 36 s and over two thirds of the datagrams were tail-dropped.', '',
        '| case | runs | front-end kB (busiest link) | back-end kB (busiest link) | robot kB '
        '(busiest link) | front-end kB all links | back-end kB all links | back-end messages '
        'received | back-end delay avg s | back-end delay max s | round duration max s | '
        'loop closures | wall s |',
        '| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |']
for (g, n, p), rs in groups.items():
    if g not in ('team', 'cap_priorities', 'cap_equal', 'cap_no_frontend', 'cap_paced') or n != 2:
        continue
    bl = lambda k: statistics.median(r['busiest_link'].get(k, 0) / 1e3 for r in rs)
    label = 'uncapped (full connectivity)' if g == 'team' else names[g]
    out.append(
        f"| {label} | {len(rs)} | {bl('frontend'):.0f} | {bl('backend'):.0f} | {bl('robot'):.0f} | "
        f"{med(rs, 'frontend_kb'):.0f} | {med(rs, 'backend_kb'):.0f} | {med(rs, 'backend_messages'):.0f} | "
        f"{med(rs, 'backend_delay_avg_s'):.3f} | {med(rs, 'backend_delay_max_s'):.3f} | "
        f"{med(rs, 'round_duration_max_s'):.3f} | {med(rs, 'loop_closures'):.0f} | "
        f"{med(rs, 'wall_s'):.1f} |")
out += ['', 'Per directed link of the first run of each case (kB sent by module: backend, '
        'frontend, robot = loop-closure/state topics; average and largest 1-s send rate):', '',
        '| case | link | backend kB | frontend kB | robot kB | avg B/s | max B/s | packet drop '
        '(incoming) | link downs |',
        '| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |']
for (g, n, p), rs in groups.items():
    if n > 4:
        continue
    for l in rs[0]['links']:
        out.append(f"| {names.get(g, g)} ({n} robots) | {l['from']} -> {l['to']} | "
                   f"{l.get('backend', 0) / 1e3:.1f} | {l.get('frontend', 0) / 1e3:.1f} | "
                   f"{l.get('robot', 0) / 1e3:.1f} | {l['sent_avg_bytes_per_s']:.0f} | "
                   f"{l['sent_max_bytes_per_s']:.0f} | {l['packet_drop']:.3f} | {l['downs']} |")
print('\n'.join(out))
