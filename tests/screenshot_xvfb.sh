#!/usr/bin/env bash
# Runs the real workstation window under Xvfb with software Vulkan (lavapipe), takes a
# screenshot with `sitescan --screenshot` and checks that a PNG of the window's size came out.
#
#   tests/screenshot_xvfb.sh [OUT.png] [AFTER_SECS] [SOURCE]
#
# Installs xvfb and mesa-vulkan-drivers when they are missing (Debian). Uses the debug binary
# unless SITESCAN_BIN names another.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-target/screenshot.png}
after=${2:-10}
source=${3:-demo}

need=()
command -v Xvfb >/dev/null 2>&1 || need+=(xvfb)
ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1 || need+=(mesa-vulkan-drivers)
if [ ${#need[@]} -gt 0 ]; then
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo=sudo
  echo "tests/screenshot_xvfb.sh: installing ${need[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${need[@]}" >/dev/null
fi

bin=${SITESCAN_BIN:-}
if [ -z "$bin" ]; then
  cargo build -p sitescan --bin sitescan
  bin=${CARGO_TARGET_DIR:-target}/debug/sitescan
fi

# A free display number.
display=99
while [ -e "/tmp/.X11-unix/X$display" ] || [ -e "/tmp/.X$display-lock" ]; do display=$((display + 1)); done
Xvfb ":$display" -screen 0 1600x1000x24 -nolisten tcp >/dev/null 2>&1 &
xvfb=$!
trap 'kill "$xvfb" 2>/dev/null || true' EXIT
for _ in $(seq 50); do [ -e "/tmp/.X11-unix/X$display" ] && break; sleep 0.1; done

rm -f "$out"
mkdir -p "$(dirname "$out")"
# lavapipe only: the software rasterizer, the same on every machine.
DISPLAY=":$display" WAYLAND_DISPLAY="" WGPU_BACKEND=vulkan \
  VK_ICD_FILENAMES=$(ls /usr/share/vulkan/icd.d/lvp_icd*.json | head -1) \
  timeout 300 "$bin" --screenshot "$out" --after-secs "$after" "$source"

# A PNG, and the size of the window (1600 x 1000 logical pixels at scale 1).
python3 - "$out" <<'PY'
import struct, sys
path = sys.argv[1]
data = open(path, "rb").read()
assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
w, h = struct.unpack(">II", data[16:24])
assert w >= 800 and h >= 500, f"{path}: {w} x {h} is smaller than the window's minimum"
print(f"{path}: PNG {w} x {h}, {len(data)} bytes")
PY
