#!/usr/bin/python3
"""One JSON line summarizing a keyframe team run of bench/robot/run (keyframes.sh).

kf_row.py RUN_DIR NAME GROUP ROBOTS PATH_M KILL_AT_S
Reads RUN_DIR/out/robotK/{summary.json,log.jsonl}, RUN_DIR/check.json (kf_check.py) and
RUN_DIR/eval.json (`chorus eval --loops`).
"""
import json, sys

d, name, group, n, path_m, kill_at = sys.argv[1:7]
n = int(n)
s = [json.load(open(f'{d}/out/robot{i}/summary.json')) for i in range(n)]
c = json.load(open(f'{d}/check.json'))
e = json.load(open(f'{d}/eval.json'))
lc = e.get('loop_closures', {})


def start_lines(path):
    # A process killed mid-write leaves a torn last line; the restart's first line follows it.
    out = []
    for l in open(path):
        i = l.rfind('{"event":"start"')
        if i < 0:
            continue
        try:
            out.append(json.loads(l[i:]))
        except json.JSONDecodeError:
            pass
    return out


starts = start_lines(f'{d}/out/robot1/log.jsonl')
f = [x['frontend'] for x in s]


def total(key):
    return sum(x[key] for x in f)


# Back-end delivery delay (publish -> delivery, the comms stats of topic "backend") over every
# link of every robot: the largest, and the mean weighted by messages.
count = sum_s = 0.0
max_s = 0.0
links = []
for x in s:
    for l in x['links']:
        t = l['delay_by_topic'].get('backend')
        if t and t['count']:
            count += t['count']
            sum_s += t['avg_s'] * t['count']
            max_s = max(max_s, t['max_s'])
        links.append({'from': x['robot'], 'to': l['peer'], **l['bytes_sent_by_module'],
                      'sent_avg_bytes_per_s': l['bandwidth_sent_avg_bytes_per_s'],
                      'sent_max_bytes_per_s': l['bandwidth_sent_max_bytes_per_s'],
                      'packet_drop': l['packet_drop'], 'downs': l['link_downs']})
wall = max(x['wall_time_s'] for x in s)
busiest = max(links, key=lambda l: l.get('frontend', 0)) if links else {}
print(json.dumps({
    'name': name, 'group': group, 'robots': n, 'path_m': float(path_m),
    'kill_at_s': float(kill_at),
    'keyframes': sum(x['keyframes'] for x in s),
    'coarse_nodes': sum(x['coarse_nodes'] for x in s),
    'bow_published': total('bow_published'), 'bow_received': total('bow_received'),
    'bow_recovered': total('bow_recovered'), 'bow_missing': total('bow_missing'),
    'resend_requests': total('resend_requests_sent'),
    'bow_matches': total('bow_matches'), 'verified': total('verified'),
    'loop_closures': c['loop_closures'], 'inter_robot': c['inter_robot_loop_closures'],
    'inliers': lc.get('inliers'), 'inlier_fraction': lc.get('inlier_fraction'),
    'inter_robot_inliers': lc.get('inter_robot_inliers'),
    'all_once': c['all_once'],
    'in_global_frame': sum(bool(x['in_global_frame']) for x in s),
    'ate_m': e.get('ate_m'),
    'wall_s': wall, 'rounds': sum(x['rounds_led'] for x in s),
    'round_duration_max_s': max(x['backend']['round_duration_max_s'] for x in s),
    'round_duration_avg_s': max(x['backend']['round_duration_avg_s'] for x in s),
    'backend_delay_avg_s': sum_s / count if count else None, 'backend_delay_max_s': max_s,
    'backend_messages': count,
    'backend_kb': sum(x['backend_sent_bytes'] for x in s) / 1e3,
    'frontend_kb': sum(x['frontend_bytes_sent'] for x in s) / 1e3,
    'backlog': sum(x['backlog'] for x in s),
    'duplicates_received': sum(x['duplicates_received'] for x in s),
    'busiest_link': busiest, 'links': links,
    'restored_keyframes': starts[-1].get('restored_keyframes') if len(starts) > 1 else None,
    'restored_lcs': starts[-1].get('restored_loop_closures') if len(starts) > 1 else None,
    'starts_robot1': len(starts),
    'stop_reasons': sorted({x['stop_reason'] for x in s}),
}))
