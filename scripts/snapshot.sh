#!/usr/bin/env bash
# Renders a Rerun recording to a PNG without a display: the native viewer, headless, on
# 127.0.0.1, drawing in software (Mesa's Vulkan CPU driver, lavapipe), shot through the SDK's
# viewer client. The recording's own blueprint decides what is on screen.
#
#   scripts/snapshot.sh FILE.rrd OUT.png [WIDTHxHEIGHT] [SECONDS]
#
# Set-up on first use (idempotent): Debian's mesa-vulkan-drivers, and rerun-sdk 0.36.3 (the
# SDK's version) in a venv under ~/.cache/ngdf/rerun-venv. SECONDS (default 15) is how long the
# viewer gets to load and draw before the shot; a large recording may want more.
set -euo pipefail
if [[ $# -lt 2 ]]; then
    echo "usage: $0 FILE.rrd OUT.png [WIDTHxHEIGHT] [SECONDS]" >&2
    exit 2
fi
rrd=$(realpath "$1")
out=$(realpath -m "$2")
size=${3:-1600x1000}
wait_s=${4:-15}
[[ -f "$rrd" ]] || { echo "snapshot: no recording at $rrd" >&2; exit 1; }

venv="$HOME/.cache/ngdf/rerun-venv"
if ! ls /usr/share/vulkan/icd.d/lvp_icd*.json > /dev/null 2>&1; then
    echo "snapshot: installing Debian's mesa-vulkan-drivers (software Vulkan)" >&2
    if [[ $(id -u) -eq 0 ]]; then apt-get install -y -q mesa-vulkan-drivers > /dev/null; else sudo apt-get install -y -q mesa-vulkan-drivers > /dev/null; fi
fi
if [[ ! -x "$venv/bin/python" ]] || ! "$venv/bin/python" -c "import rerun" 2> /dev/null; then
    echo "snapshot: installing rerun-sdk==0.36.3 into $venv" >&2
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q rerun-sdk==0.36.3
fi
viewer=$("$venv/bin/python" -c "import rerun_cli, os; print(os.path.join(os.path.dirname(rerun_cli.__file__), 'rerun'))")

# A free port on loopback, so two snapshots never meet.
port=$("$venv/bin/python" -c "import socket; s = socket.socket(); s.bind(('127.0.0.1', 0)); print(s.getsockname()[1])")
log=$(mktemp)
# The viewer binary itself (not the Python wrapper, whose death would leave it running).
"$viewer" --headless --bind 127.0.0.1 --port "$port" --window-size "$size" "$rrd" > "$log" 2>&1 &
pid=$!
trap 'kill $pid 2> /dev/null || true; wait $pid 2> /dev/null || true; rm -f "$log"' EXIT
sleep "$wait_s"
if ! kill -0 $pid 2> /dev/null; then
    echo "snapshot: the viewer exited early:" >&2
    cat "$log" >&2
    exit 1
fi
mkdir -p "$(dirname "$out")"
"$venv/bin/python" - "$port" "$out" << 'PY'
import sys
from rerun.experimental import ViewerClient

port, out = sys.argv[1], sys.argv[2]
ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy").save_screenshot(out)
PY
# The screenshot is written by the viewer; give it a moment to land.
for _ in $(seq 1 20); do [[ -s "$out" ]] && break; sleep 0.5; done
[[ -s "$out" ]] || { echo "snapshot: the viewer wrote no $out" >&2; cat "$log" >&2; exit 1; }
echo "wrote $out"
