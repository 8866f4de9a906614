#!/usr/bin/env bash
# Live link under load: 10 Hz OS1-128 clouds with all their fields served over loopback for
# SECONDS (default 300), with teleop twists at 10 Hz the whole time.
#
#   benches/link_load.sh [DATA_DIR]        (SECONDS=300, SIM_S=6 by default)
#
# Simulates SIM_S seconds of the robot dog on site 0 (`sitescan sim`: raw and registered
# OS1-128 clouds at 10 Hz, IMU at 200 Hz, odometry, /tf, /scan), serves the file in a loop at
# its recorded pace (`sitescan serve --loop`, each message stamped when it is sent), and
# connects the workstation's link client (`sitescan connect --all --teleop-probe`), which
# decodes every message. Prints the machine and the table that BENCHMARKS.md holds; the raw
# report is DATA_DIR/connect.json (default target/bench-data/link).
set -euo pipefail
cd "$(dirname "$(realpath "$0")")/.."

TARGET=${CARGO_TARGET_DIR:-target}
DIR=$(realpath -m "${1:-$TARGET/bench-data/link}")
SECONDS_RUN=${SECONDS:-300}
SIM_S=${SIM_S:-6}
mkdir -p "$DIR"

echo "== build (release)" >&2
cargo build -q --release -p sitescan
BIN=$TARGET/release/sitescan

if [[ ! -f "$DIR/os1.mcap" ]]; then
    echo "== simulating $SIM_S s of site 0" >&2
    "$BIN" sim --site 0 --robot dog --duration "$SIM_S" --out "$DIR/os1.mcap" >&2
fi
"$BIN" info "$DIR/os1.mcap" >&2

"$BIN" serve "$DIR/os1.mcap" --loop --listen 127.0.0.1:0 >"$DIR/serve.out" 2>"$DIR/serve.err" &
SERVER=$!
trap 'kill $SERVER 2>/dev/null || true' EXIT
for _ in $(seq 100); do
    URL=$(grep -o 'ws://[0-9.:]*' "$DIR/serve.out" || true)
    [[ -n "$URL" ]] && break
    sleep 0.1
done
[[ -n "$URL" ]] || { echo "the server never said where it listens" >&2; cat "$DIR/serve.err" >&2; exit 1; }

load_before=$(cut -d' ' -f1-3 /proc/loadavg)
echo "== connecting to $URL for $SECONDS_RUN s" >&2
"$BIN" connect "$URL" --all --duration "$SECONDS_RUN" --teleop-probe $((SECONDS_RUN * 10 - 20)) \
    --json >"$DIR/connect.json"
load_after=$(cut -d' ' -f1-3 /proc/loadavg)
kill -INT $SERVER 2>/dev/null || true

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)," \
    "load average $load_before before, $load_after after"
python3 - "$DIR/connect.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
m, lat, tele = r["memory"], r["latency_ms"], r["teleop_round_trip_ms"]
print(f"run: {r['duration_s']:.0f} s, {r['connects']} connection(s), dropped {r['dropped']}, "
      f"malformed {r['malformed']}")
print("| topic | type | received Hz | MB/s |")
print("|---|---|---|---|")
for t in r["topics"]:
    rate = t["rate_hz"] or 0.0
    print(f"| {t['topic']} | {t['schema_name']} | {rate:.2f} | {t['bytes'] / r['duration_s'] / 1e6:.2f} |")
print()
print(f"message latency p50 {lat['p50']:.2f} ms, p99 {lat['p99']:.2f} ms, max {lat['max']:.1f} ms "
      f"(n = {lat['n']}); {r['late']} messages later than 300 ms")
print(f"teleop round trip p50 {tele['p50']:.2f} ms, p99 {tele['p99']:.2f} ms, max {tele['max']:.1f} ms "
      f"(n = {tele['n']})")
growth = m["last_mib"] - m["after_warmup_mib"]
print(f"client memory: {m['first_mib']:.0f} MiB at the start, {m['after_warmup_mib']:.0f} MiB after "
      f"warm-up, {m['last_mib']:.0f} MiB at the end ({growth:+.1f} MiB), {m['max_mib']:.0f} MiB at most "
      f"({m['samples']} samples)")
PY
