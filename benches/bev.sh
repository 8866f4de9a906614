#!/usr/bin/env bash
# BEV projection and map insert speed: sitescan (core/benches/bev.rs) next to a NumPy peer
# (benches/bev_peer.py) projecting the same final map into the same grids, in one run.
#
#   benches/bev.sh [DATA_DIR]        (SWEEPS=200, REPS=5 by default; PYTHON=... to override)
#
# Simulates SWEEPS registered OS1-128 scans of the dog walking site 0's survey route, inserts
# them into a VoxelMap with an incremental BEV update after each, projects the final map in
# full, writes it to DATA_DIR (default $CARGO_TARGET_DIR/bench-data/bev, else
# target/bench-data/bev), runs the peer on it (which checks
# its planes against sitescan's bit for bit), and prints the machine and the table that
# BENCHMARKS.md holds. Raw JSON results: DATA_DIR/rust.json, DATA_DIR/python.json.
set -euo pipefail
cd "$(dirname "$(realpath "$0")")/.."

TARGET=${CARGO_TARGET_DIR:-target}
DIR=$(realpath -m "${1:-$TARGET/bench-data/bev}")
SWEEPS=${SWEEPS:-200}
REPS=${REPS:-5}
VENV=$TARGET/peers-venv
mkdir -p "$DIR"

if [[ -z "${PYTHON:-}" ]]; then
    if [[ ! -x "$VENV/bin/python" ]]; then
        echo "== creating $VENV (tests/peers/requirements.txt)" >&2
        python3 -m venv "$VENV"
        "$VENV/bin/pip" install -q -r tests/peers/requirements.txt
    fi
    PYTHON="$VENV/bin/python"
fi

echo "== build" >&2
cargo bench -q -p sitescan-core --bench bev --no-run >&2
load_before=$(cut -d' ' -f1-3 /proc/loadavg)
echo "== sitescan (Rust): $SWEEPS sweeps, $REPS repetitions of the full projections" >&2
cargo bench -q -p sitescan-core --bench bev -- "$DIR" --sweeps "$SWEEPS" --reps "$REPS" >/dev/null
echo "== NumPy peer, $REPS repetitions" >&2
"$PYTHON" benches/bev_peer.py "$DIR" --reps "$REPS" --json "$DIR/python.json" >/dev/null
load_after=$(cut -d' ' -f1-3 /proc/loadavg)

"$PYTHON" - "$DIR/rust.json" "$DIR/python.json" "$load_before" "$load_after" <<'PY'
import json, os, platform, sys

r = json.load(open(sys.argv[1]))
p = json.load(open(sys.argv[2]))
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
print(f"machine: {os.cpu_count()} cores (nproc), {cpu}, {platform.system()} {platform.release()}")
print(f"load average (1/5/15 min) before: {sys.argv[3]}, after: {sys.argv[4]}")
print(f"Python {p['versions']['python']}, numpy {p['versions']['numpy']}; one thread on both sides")
print(f"{r['sweeps']} scans, {r['scan_points']:,} scan points, final map {r['map_points']:,} points (5 cm voxels)")
print()
mp = lambda n, s: f"{n / s / 1e6:.1f} Mpts/s"
print("| what | points | time | points/s | vs NumPy (best formulation) |")
print("|---|---|---|---|---|")
n = r["scan_points"]
print(f"| map insert, {r['sweeps']} scans into a growing map | {n:,} scan points | {r['insert_s']:.3f} s "
      f"(median {r['insert_median_ms']:.2f} ms, max {r['insert_max_ms']:.2f} ms per scan) | {mp(n, r['insert_s'])} | |")
print(f"| voxel lookup alone, one entry per voxel, std SipHash | {n:,} | {r['voxel_lookup_std_s']:.3f} s | {mp(n, r['voxel_lookup_std_s'])} | |")
print(f"| voxel lookup alone, one entry per voxel, GridHasher | {n:,} | {r['voxel_lookup_grid_s']:.3f} s | {mp(n, r['voxel_lookup_grid_s'])} | |")
print(f"| voxel lookup alone, `VoxelIndex` (4x4x4 bricks, GridHasher; {r['bricks']:,} bricks) | {n:,} | {r['voxel_lookup_bricks_s']:.3f} s | {mp(n, r['voxel_lookup_bricks_s'])} | |")
print(f"| BEV incremental `update`, 30 m grid, after each scan | {n:,} scan points ({r['updated_points']:,} new or raised voxels) "
      f"| {r['update_s']:.3f} s (median {r['update_median_ms']:.2f} ms, max {r['update_max_ms']:.2f} ms per scan) "
      f"| {mp(n, r['update_s'])} of scan | |")
m = r["map_points"]
for name, label in [("roi30", "30 m x 30 m around the start"), ("site", "whole site + 10 m")]:
    f = r["full"][name]
    px = f["pixels"]
    peer = p["grids"][name]
    best_peer = min(peer.values(), key=lambda v: v["median_s"])
    which = min(peer, key=lambda k: peer[k]["median_s"])
    print(f"| BEV full `project`, {label} ({px:,} px) | {m:,} map points | {f['project_s'] * 1e3:.2f} ms "
          f"(best {f['project_best_s'] * 1e3:.2f}) | {mp(m, f['project_s'])} | {best_peer['median_s'] / f['project_s']:.1f}x |")
    for k, v in peer.items():
        print(f"| NumPy `{k}`, {label} | {m:,} | {v['median_s'] * 1e3:.2f} ms (best {v['best_s'] * 1e3:.2f}) "
              f"| {mp(m, v['median_s'])} | {'(best)' if k == which else ''} |")
    print(f"| `to_rgb8` (height from the ground, density, intensity), {label} | {px:,} px | {f['to_rgb8_s'] * 1e3:.2f} ms | | |")
print(f"| geometric detection, 30 m x 30 m at 0.05 m/px (600 x 600 px, planes ready; {r['detections']} scaffolds found) "
      f"| | {r['detect_roi30_s'] * 1e3:.2f} ms (best {r['detect_roi30_best_s'] * 1e3:.2f}; planes {r['detect_planes_s'] * 1e3:.2f} ms) "
      f"| {r['detect_roi30_s'] * 10 * 100:.1f} % of a 10 Hz frame | |")
print()
print("Times: medians of the repetitions for the full projections (best in parentheses); inserts and")
print("updates once per scan, summed. \"vs NumPy\": the faster NumPy formulation's median time over")
print("sitescan's (above 1: sitescan is faster). The peer checked its planes against sitescan's bit for bit.")
PY
