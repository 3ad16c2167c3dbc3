#!/usr/bin/env bash
# The main job: provisions MuJoCo, builds the toolkit (optimised) and runs the demo.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
scripts/setup-mujoco.sh
cargo build --release --locked --bin ngdf
cargo run --release --locked --quiet --bin ngdf -- info
# The end-to-end default on one procedural mug; stages already in runs/demo are reused.
cargo run --release --locked --quiet --bin ngdf -- demo "$@"
