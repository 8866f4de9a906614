#!/usr/bin/env bash
# Runs every test of sitescan on a fresh machine: installs what the tests need when it is
# missing (the Python peers that write and read recordings), generates the peer fixtures, then
# runs the Rust test suite. CI calls exactly this (.ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD

# --- Python peers (PyPI mcap, mcap-ros2-support, mcap-ros1-support, rosbags) in a venv -------
venv=$root/target/peers-venv
req=$root/tests/peers/requirements.txt
stamp=$venv/.requirements.sha256
want=$(sha256sum "$req" | cut -d' ' -f1)
if [ ! -x "$venv/bin/python" ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "tests/run.sh: installing the Python test peers into $venv"
  rm -rf "$venv"
  python3 -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$req"
  echo "$want" > "$stamp"
fi
export SITESCAN_PEER_PYTHON=$venv/bin/python

# --- Fixtures written by the peers, and their self-check --------------------------------------
fixtures=$root/target/fixtures
rm -rf "$fixtures"
"$SITESCAN_PEER_PYTHON" tests/peers/make_fixtures.py "$fixtures"
"$SITESCAN_PEER_PYTHON" tests/peers/read_check.py "$fixtures"
export SITESCAN_FIXTURES=$fixtures

# --- Software Vulkan (lavapipe) for the headless workstation tests (tests/ui_*.rs) ------------
if ! ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then
  echo "tests/run.sh: installing mesa-vulkan-drivers (lavapipe) for the UI tests"
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo=sudo
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq mesa-vulkan-drivers >/dev/null
fi

# --- The Rust suite ---------------------------------------------------------------------------
cargo test --workspace
