# Keyframe-mission runs of bench/robot/run (sourced: uses BIN, W, log). Each run starts N
# `chorus robot` processes on loopback on a `chorus simulate --keyframes` tunnels mission and
# appends one JSON line (bench/robot/kf_row.py) to $W/kf_runs.jsonl.

KF_SPEED="${ROBOT_KF_SPEED:-5}"
KF_SEED=4
KF_NODE="node: {settle_s: ${ROBOT_KF_SETTLE_S:-1.0}}"

# kf_mission N PATH_M: generates (once) the keyframe mission; prints its directory.
kf_mission() {
  local d="$W/kf_mission_n$1_p$2"
  if [ ! -d "$d" ]; then
    "$BIN" simulate --keyframes --robots "$1" --path-length "$2" --seed "$KF_SEED" \
      --no-kimera-csv -o "$d" >"$d.txt"
  fi
  echo "$d"
}

# run_kf_team NAME GROUP N PATH_M KILL_AT_S EXTRA_YAML: one team run in $W/NAME. KILL_AT_S > 0:
# robot 1 gets SIGKILL that many wall seconds after the mission start and restarts 1.5 s later.
# EXTRA_YAML is appended to every robot's config (comms, budgets, priorities, frontend); it
# must hold the node: block (KF_NODE by default).
run_kf_team() {
  local name="$1" group="$2" n="$3" path_m="$4" kill_at="$5" extra="${6:-$KF_NODE}" d="$W/$1"
  local mission
  mission=$(kf_mission "$n" "$path_m")
  mkdir -p "$d"
  "$BIN" comms-keygen -o "$d/team.key" >/dev/null
  local ports
  ports=$(/usr/bin/python3 -c "
import socket
s = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range($n)]
for x in s: x.bind(('127.0.0.1', 0))
print(' '.join(str(x.getsockname()[1]) for x in s))")
  {
    echo "team_key_file: team.key"
    echo "robots:"
    local i=0
    for p in $ports; do echo "  - {id: $i, address: 127.0.0.1, port: $p}"; i=$((i + 1)); done
  } >"$d/roster.yaml"
  local start
  start=$(/usr/bin/python3 -c "import time; print(repr(time.time() + 2.0))")
  local pids=()
  for ((i = 0; i < n; i++)); do
    cat >"$d/robot$i.yaml" <<YAML
robot_id: $i
roster: roster.yaml
mission_dir: $(realpath "$mission")
output_dir: out/robot$i
replay_speed: $KF_SPEED
start_unix_s: $start
max_wall_s: 400
log_level: warn
$extra
YAML
    "$BIN" robot --config "$d/robot$i.yaml" >>"$d/robot$i.txt" 2>&1 &
    pids+=($!)
  done
  if [ "$kill_at" != 0 ]; then
    /usr/bin/python3 -c "import time; time.sleep(max(0.0, $start + $kill_at - time.time()))"
    kill -9 "${pids[1]}"
    wait "${pids[1]}" 2>/dev/null || true
    sleep 1.5
    "$BIN" robot --config "$d/robot1.yaml" >>"$d/robot1.txt" 2>&1 &
    pids[1]=$!
  fi
  local failed=0
  for p in "${pids[@]}"; do wait "$p" || failed=1; done
  [ "$failed" = 0 ] || { log "$name: a robot failed"; tail -5 "$d"/robot*.txt >&2; exit 1; }
  local outs=()
  for ((i = 0; i < n; i++)); do outs+=("$d/out/robot$i"); done
  /usr/bin/python3 bench/robot/kf_check.py "$mission" "$d/eval" "${outs[@]}" >"$d/check.json"
  "$BIN" eval "$d/eval/est" "$d/eval/gt" --loops "$d/eval/loops.g2o" --json "$d/eval.json" \
    >"$d/eval.txt"
  /usr/bin/python3 bench/robot/kf_row.py "$d" "$name" "$group" "$n" "$path_m" "$kill_at" \
    >>"$W/kf_runs.jsonl"
}
