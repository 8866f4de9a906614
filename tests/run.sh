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

# --- Live-link peers: npm @foxglove/ws-protocol-examples (the protocol's reference server and
# clients) and PyPI foxglove-sdk (the SDK's server), pinned, each in its own folder of target/ ----
node_peers=$root/target/peers-node
node_want="@foxglove/ws-protocol-examples@0.10.0"
if [ ! -f "$node_peers/node_modules/@foxglove/ws-protocol-examples/package.json" ] \
  || [ "$(cat "$node_peers/.want" 2>/dev/null)" != "$node_want" ]; then
  echo "tests/run.sh: installing $node_want into $node_peers"
  rm -rf "$node_peers" && mkdir -p "$node_peers"
  (cd "$node_peers" && npm install --silent --no-audit --no-fund "$node_want")
  echo "$node_want" > "$node_peers/.want"
fi
export SITESCAN_PEER_NODE_MODULES=$node_peers/node_modules
link_venv=$root/target/link-peers-venv
link_req=$root/tests/peers/requirements-link.txt
link_want=$(sha256sum "$link_req" | cut -d' ' -f1)
if [ ! -x "$link_venv/bin/python" ] || [ "$(cat "$link_venv/.requirements.sha256" 2>/dev/null)" != "$link_want" ]; then
  echo "tests/run.sh: installing the live-link Python peers into $link_venv"
  rm -rf "$link_venv"
  python3 -m venv "$link_venv"
  "$link_venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$link_req"
  echo "$link_want" > "$link_venv/.requirements.sha256"
fi
export SITESCAN_LINK_PYTHON=$link_venv/bin/python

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
