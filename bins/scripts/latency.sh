#!/usr/bin/env bash
# Tick latency of the robot binary against the MuJoCo bridge over iceoryx2 (docs/benchmarks.md):
# RUNS runs of DURATION s at each speed, each binary given, interleaved (so that the machine's other
# load falls on all of them alike). Each process is pinned to its own core at SCHED_FIFO 40.
#   bins/scripts/latency.sh OUT_DIR NAME=BINARY [NAME=BINARY ...]
# Env: RUNS (3), DURATION (20), SPEEDS ("1.0 2.0"), LOG (1; 0 runs without the MCAP log), ROBOT_ARGS (more
# arguments for the binary, e.g. "--command-vx-range -1 3" for runs above 2 m/s), RECORD (0; 1 also writes the
# bridge's true state to OUT_DIR/NAME_SPEED_RUN.npz, `bridge --record`). Writes OUT_DIR/NAME_SPEED_RUN.{robot,bridge}.json
# (and OUT_DIR/NAME_SPEED_RUN.mcap with LOG=1) and prints one line per run: name speed run median p99 p999 max misses(>400 µs) fell mean_speed.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=$1; shift
mkdir -p "$out"
RUNS=${RUNS:-3}; LOG=${LOG:-1}; DURATION=${DURATION:-20}; SPEEDS=${SPEEDS:-"1.0 2.0"}
PY=${PY:-.venv/bin/python}
for run in $(seq 1 "$RUNS"); do
  for speed in $SPEEDS; do
    for nb in "$@"; do
      name=${nb%%=*}; bin=${nb#*=}
      logargs=(); [ "$LOG" = 1 ] && logargs=(--log "$out/${name}_${speed}_${run}.mcap")
      recargs=(); [ "${RECORD:-0}" = 1 ] && recargs=(--record "$out/${name}_${speed}_${run}.npz")
      prefix="lat_${name}_${speed/./_}_${run}_$$"
      taskset -c 0 chrt -f 40 "$bin" --transport shm --shm-prefix "$prefix" --speed "$speed" --arm-on-connect \
        ${logargs[@]+"${logargs[@]}"} ${ROBOT_ARGS:-} --duration $((DURATION + 1)) > "$out/${name}_${speed}_${run}.robot.json" 2> "$out/${name}_${speed}_${run}.robot.err" &
      rpid=$!
      sleep 0.3
      taskset -c 1 chrt -f 40 "$PY" -m cassie_control bridge --transport shm --shm-prefix "$prefix" --duration "$DURATION" \
        ${recargs[@]+"${recargs[@]}"} > "$out/${name}_${speed}_${run}.bridge.json" 2> "$out/${name}_${speed}_${run}.bridge.err" || true
      wait "$rpid" || true
      "$PY" - "$out/${name}_${speed}_${run}" "$name" "$speed" "$run" <<'PYEOF'
import json, sys
base, name, speed, run = sys.argv[1:]
r = json.loads(open(base + ".robot.json").read().strip().splitlines()[-1])
b = json.loads(open(base + ".bridge.json").read().strip().splitlines()[-1])
l = r["latency_us"]
print(name, speed, run, l["n"], l["median"], l["p99"], l["p999"], l["max"], l["deadline_misses"], b["fell"], round(b["mean_speed"], 3),
      "load", open("/proc/loadavg").read().split()[0], flush=True)
PYEOF
    done
  done
done
