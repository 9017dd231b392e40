#!/usr/bin/python3
"""Independent check of the comms statistics: counts, with an AF_PACKET capture on lo (root),
the UDP payload bytes leaving each robot's port while `chorus comms-bench` runs, and compares
them with each robot's per-link socket counters and ENet's totalSentData from the bench JSON.
Usage: capture_check.py CHORUS WORKDIR -- <comms-bench flags>"""
import json, os, socket, struct, subprocess, sys, threading

chorus, workdir = sys.argv[1], sys.argv[2]
flags = sys.argv[sys.argv.index('--') + 1:]
os.makedirs(workdir, exist_ok=True)
out = os.path.join(workdir, 'bench.json')
counts, stop = {}, threading.Event()
s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(0x0800))
s.bind(('lo', 0))
s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 32 << 20)
s.settimeout(0.1)

def run():
    while not stop.is_set():
        try:
            data, addr = s.recvfrom(70000)
        except socket.timeout:
            continue
        if addr[2] != socket.PACKET_HOST or len(data) < 42 or data[23] != 17:
            continue
        ihl = (data[14] & 15) * 4
        sport, _, ulen = struct.unpack('!HHH', data[14 + ihl:14 + ihl + 6])
        c = counts.setdefault(sport, [0, 0])
        c[0] += ulen - 8
        c[1] += 1

t = threading.Thread(target=run)
t.start()
cmd = [chorus, 'comms-bench', '--workdir', workdir, '--json', out] + flags
subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
stop.set()
t.join()
d = json.load(open(out))
worst = 0.0
print('| robot | counters (bytes) | ENet totalSentData | capture (bytes) | difference |')
print('| --- | --- | --- | --- | --- |')
for c in d['socket_checks']:
    r = json.load(open(os.path.join(workdir, 'robot%d.json' % c['robot'])))
    port = r['stats']['host_port']
    cap = counts.get(port, [0, 0])[0]
    diff = abs(c['links_sum_bytes'] - cap) / cap if cap else float('nan')
    worst = max(worst, diff)
    print('| %d | %d | %d | %d | %.4f %% |' % (c['robot'], c['links_sum_bytes'], c['enet_total_sent_bytes'], cap, 100 * diff))
print()
print('command: `' + ' '.join(cmd) + '`; worst difference %.4f %%' % (100 * worst))
