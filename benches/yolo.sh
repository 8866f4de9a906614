#!/usr/bin/env bash
# YOLO inference speed: sitescan's tract detector (core/benches/yolo.rs, one thread) next to
# onnxruntime (tests/peers/run_onnx.py bench, 1 and 2 threads) on the same model and the same
# letterboxed BEV-like input, in one run, for every model in tests/data/yolo/.
#
#   benches/yolo.sh [MODEL.onnx ...]   (RUNS=20, PROFILE=bench by default; PYTHON=... to override)
#
# Prints the machine and the table that BENCHMARKS.md holds. Raw JSON lines go to
# $CARGO_TARGET_DIR/bench-data/yolo (else target/bench-data/yolo).
set -euo pipefail
cd "$(dirname "$(realpath "$0")")/.."

TARGET=${CARGO_TARGET_DIR:-target}
DIR=$(realpath -m "$TARGET/bench-data/yolo")
RUNS=${RUNS:-20}
PROFILE=${PROFILE:-bench}  # PROFILE=dev reuses the test build (opt-level 2) when a release build is too slow
VENV=$TARGET/peers-venv
mkdir -p "$DIR"
if [[ $# -gt 0 ]]; then models=("$@"); else models=(tests/data/yolo/*.onnx); fi

if [[ -z "${PYTHON:-}" ]]; then
    if [[ ! -x "$VENV/bin/python" ]]; then
        echo "== creating $VENV (tests/peers/requirements.txt)" >&2
        python3 -m venv "$VENV"
        "$VENV/bin/pip" install -q -r tests/peers/requirements.txt
    fi
    PYTHON="$VENV/bin/python"
fi

echo "== build" >&2
cargo bench -q --profile "$PROFILE" -p sitescan-core --bench yolo --no-run >&2
echo "machine: $(nproc) cores, $(lscpu | grep 'Model name' | sed 's/Model name: *//')"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
echo
echo "| model | input | tract 1 thread (ms) | tract detect, with letterbox + NMS (ms) | onnxruntime 1 thread (ms) | onnxruntime 2 threads (ms) | tract / ort 1 thread | tract / ort 2 threads |"
echo "|---|---|---|---|---|---|---|---|"
for m in "${models[@]}"; do
    abs=$(realpath "$m")
    name=$(basename "$m" .onnx)
    input=$DIR/$name.input.f32
    cargo bench -q --profile "$PROFILE" -p sitescan-core --bench yolo -- "$abs" "$input" --runs "$RUNS" > "$DIR/$name.tract.json"
    "$PYTHON" tests/peers/run_onnx.py bench "$abs" "$input" --threads 1 --runs "$RUNS" > "$DIR/$name.ort1.json"
    "$PYTHON" tests/peers/run_onnx.py bench "$abs" "$input" --threads 2 --runs "$RUNS" > "$DIR/$name.ort2.json"
    "$PYTHON" - "$DIR/$name.tract.json" "$DIR/$name.ort1.json" "$DIR/$name.ort2.json" "$name" <<'PY'
import json, sys
t, o1, o2 = (json.load(open(p)) for p in sys.argv[1:4])
ti, a, b = t["infer_median_ms"], o1["median_ms"], o2["median_ms"]
w, h = t["input"]
print(f"| {sys.argv[4]} | {w}x{h} | {ti:.1f} | {t['detect_median_ms']:.1f} | {a:.1f} | {b:.1f} | {ti / a:.1f} | {ti / b:.1f} |")
PY
done
echo
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
