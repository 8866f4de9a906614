#!/usr/bin/env bash
# PointCloud2 decoding throughput, sitescan next to the raw read speed of the file, zstd's own
# limit and the Python mcap-ros2-support reader, on the same generated MCAPs, in one run.
#
#   benches/decode_pointcloud2.sh [DATA_DIR]        (REPS=3 by default; PYTHON=... to override)
#   BENCH_NICE=-15 benches/decode_pointcloud2.sh    (on a shared machine, see below)
#
# Generates ~1.1 GB of OS1-128 clouds (uncompressed and zstd chunks) into DATA_DIR (default
# target/bench-data/decode_pointcloud2) unless they are there, builds and runs the Rust bench
# (core/benches/decode_pointcloud2.rs), runs benches/decode_pointcloud2_peer.py, and prints the
# machine and the table that BENCHMARKS.md holds. Raw JSON results go to DATA_DIR/results/.
set -euo pipefail
SCRIPT=$(realpath "$0")
cd "$(dirname "$SCRIPT")/.."

# On a machine shared with other work (builds, fuzzers), wall-clock timings of parallel code
# mostly measure the other work. BENCH_NICE raises this run's scheduling weight: with
# autogroups (/proc/sys/kernel/sched_autogroup_enabled = 1) a process's nice value only counts
# inside its session, so the session's autogroup is reniced (needs root for negative values).
if [[ -n "${BENCH_NICE:-}" && -z "${BENCH_NICE_DONE:-}" ]]; then
    export BENCH_NICE_DONE=1
    exec setsid bash -c 'echo "$BENCH_NICE" > /proc/self/autogroup 2>/dev/null || renice -n "$BENCH_NICE" $$ >/dev/null; exec "$0" "$@"' "$SCRIPT" "$@"
fi

# Absolute: cargo runs the bench binary in core/.
DIR=$(realpath -m "${1:-target/bench-data/decode_pointcloud2}")
REPS=${REPS:-3}
VENV=target/peers-venv
FILES=("$DIR/os1_128_none.mcap" "$DIR/os1_128_zstd.mcap")
OUT="$DIR/results"
mkdir -p "$OUT"

if [[ -z "${PYTHON:-}" ]]; then
    if [[ ! -x "$VENV/bin/python" ]]; then
        echo "== creating $VENV (tests/peers/requirements.txt)" >&2
        python3 -m venv "$VENV"
        "$VENV/bin/pip" install -q -r tests/peers/requirements.txt
    fi
    PYTHON="$VENV/bin/python"
fi

if [[ ! -f "${FILES[0]}" || ! -f "${FILES[1]}" ]]; then
    mkdir -p "$DIR"
    avail_kb=$(df -Pk "$DIR" | awk 'NR == 2 { print $4 }')
    if (( avail_kb < 3 * 1024 * 1024 )); then
        echo "need ~1.6 GB free (3 GB with margin) in $DIR, have $((avail_kb / 1024)) MB" >&2
        exit 1
    fi
fi

bench=(cargo bench -q -p sitescan-core --bench decode_pointcloud2 --)
echo "== build" >&2
cargo bench -q -p sitescan-core --bench decode_pointcloud2 --no-run >&2
echo "== generate (skipped when the files exist)" >&2
"${bench[@]}" generate "$DIR" >&2

load_before=$(cut -d' ' -f1-3 /proc/loadavg)
priority="nice $(nice)"
[[ -r /proc/self/autogroup ]] && priority="$priority, $(cat /proc/self/autogroup)"
echo "== sitescan (Rust), $REPS repetitions, median" >&2
"${bench[@]}" measure "$DIR" --reps "$REPS" --json "$OUT/rust.json" >/dev/null
echo "== Python peer (mcap-ros2-support), $REPS repetitions, median" >&2
"$PYTHON" benches/decode_pointcloud2_peer.py --reps "$REPS" --json "$OUT/python.json" "${FILES[@]}"
load_after=$(cut -d' ' -f1-3 /proc/loadavg)

"$PYTHON" - "$OUT/rust.json" "$OUT/python.json" "$load_before" "$load_after" "$priority" <<'EOF'
import json, os, platform, sys

rust = json.load(open(sys.argv[1]))["files"]
peer = json.load(open(sys.argv[2]))
py = {os.path.basename(r["file"]): r for r in peer["results"]}

cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
mem_kb = next(int(l.split()[1]) for l in open("/proc/meminfo") if l.startswith("MemTotal"))
print(f"machine: {os.cpu_count()} cores (nproc), {cpu}, {mem_kb / 1024**2:.1f} GiB RAM, {platform.system()} {platform.release()}")
print(f"load average (1/5/15 min) before: {sys.argv[3]}, after: {sys.argv[4]}; this run: {sys.argv[5]}")
v = peer["versions"]
print(f"Python {v['python']}, mcap {v['mcap']}, mcap-ros2-support {v['mcap_ros2']}, numpy {v['numpy']}; "
      f"rayon threads {rust[0]['threads']}; {rust[0]['reps']} repetitions, median")
print()

runs = json.load(open(sys.argv[1]))["runs_s"]

def rate(points, nbytes, s):
    return f"{points / s / 1e6:.1f} Mpts/s, {nbytes / s / 1e9:.2f} GB/s"

print("Times are the median of the repetitions (best in parentheses). \"speed / limit\": the")
print("limit's time over the reader's; \"messages() speed-up\": the row's time over that of")
print("`Recording::messages()` (above 1: sitescan is faster).")
print()
print("| file | reader | time s, median (best) | points/s, file bytes/s (median) | speed / limit, median (best) | messages() speed-up, median (best) |")
print("|---|---|---|---|---|---|")
summary = []
for r in rust:
    name = os.path.basename(r["file"])
    p = py[name]
    assert (p["clouds"], p["points"]) == (r["clouds"], r["points"]), (name, p, r)
    fb, ub, pts = r["file_bytes"], r["uncompressed_bytes"], r["points"]
    best = lambda key: min(runs[f"{name}/{key}"])
    py_best = min(p.get("python_all_s", [p["python_s"]]))
    rows = [("raw read, 1 MB reads from the page cache", r["raw_read_s"], best("raw_read"), f"{fb / r['raw_read_s'] / 1e9:.2f} GB/s")]
    if r["compression"] == "zstd":
        limit = ("zstd alone, all cores", r["zstd_parallel_s"], best("zstd_parallel"))
        rows.append((f"zstd alone, {r['threads']} threads, no parsing (the limit)", r["zstd_parallel_s"], best("zstd_parallel"),
                     f"{ub / r['zstd_parallel_s'] / 1e9:.2f} GB/s out"))
        rows.append(("zstd alone, 1 thread", r["zstd_single_s"], best("zstd_single"), f"{ub / r['zstd_single_s'] / 1e9:.2f} GB/s out"))
        rows.append((f"zstd as mcap_read.rs does it + CRC, {r['threads']} threads", r["zstd_like_mcap_read_s"], best("zstd_like_mcap_read"),
                     f"{ub / r['zstd_like_mcap_read_s'] / 1e9:.2f} GB/s out"))
    else:
        limit = ("raw read", r["raw_read_s"], best("raw_read"))
        rows[0] = (rows[0][0] + " (the limit)",) + rows[0][1:]
    ss = (r["sitescan_s"], best("sitescan"))
    rows.append(("**sitescan `Recording::messages()`**", ss[0], ss[1], rate(pts, fb, ss[0])))
    rows.append(("sitescan `raw_messages_on().map_ahead(decode)`", r["sitescan_ahead_s"], best("sitescan_ahead"), rate(pts, fb, r["sitescan_ahead_s"])))
    rows.append(("sitescan, both fixes prototyped (bulk zstd + map_ahead)", r["sitescan_fixed_s"], best("sitescan_fixed"), rate(pts, fb, r["sitescan_fixed_s"])))
    rows.append(("Python mcap-ros2-support + NumPy", p["python_s"], py_best, rate(pts, fb, p["python_s"])))
    for i, (reader, med, bst, speed) in enumerate(rows):
        is_reader = "sitescan" in reader or "Python" in reader
        vs_limit = f"{limit[1] / med:.2f} ({limit[2] / bst:.2f})" if is_reader else ""
        ahead = "" if "messages()" in reader else f"{med / ss[0]:.2f} ({bst / ss[1]:.2f})"
        label = f"{name}: {fb / 1e9:.3f} GB, {r['compression']}" if i == 0 else ""
        print(f"| {label} | {reader} | {med:.3f} ({bst:.3f}) | {speed} | {vs_limit} | {ahead} |")
    summary.append(f"{name}: {r['clouds']} clouds, {pts} valid points; sitescan messages() / {limit[0]} = "
                   f"{limit[1] / ss[0]:.2f} (map_ahead {limit[1] / r['sitescan_ahead_s']:.2f}, both fixes {limit[1] / r['sitescan_fixed_s']:.2f}); "
                   f"sitescan / Python = {p['python_s'] / ss[0]:.2f} (map_ahead {p['python_s'] / r['sitescan_ahead_s']:.2f}, "
                   f"both fixes {p['python_s'] / r['sitescan_fixed_s']:.2f})")
print()
print("\n".join(summary))
EOF
