#!/usr/bin/env bash
# Fuzzes TARGET (default mesh_import: the OBJ/STL import path; configs: every config reader) for
# SECONDS (default 300) with cargo-fuzz on nightly Rust: `scripts/fuzz.sh [SECONDS] [TARGET]`.
# Needs `rustup toolchain install nightly` and `cargo install cargo-fuzz` (crates.io).
# Inputs that crash land in fuzz/artifacts/TARGET/; the corpus grows in fuzz/corpus/TARGET/.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
seconds="${1:-300}"
target="${2:-mesh_import}"
scripts/setup-mujoco.sh
# The fuzz binary links the whole toolkit, MuJoCo included; it has no rpath of its own.
export LD_LIBRARY_PATH="$PWD/.mujoco/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
mkdir -p "fuzz/corpus/$target"
cd fuzz
# No sanitizer: the import path is safe Rust, so the bugs to find are panics, which libFuzzer
# catches as crashes; ASan would only slow the build of the whole stack.
cargo +nightly fuzz run --sanitizer none "$target" "corpus/$target" "seeds/$target" -- \
    -max_total_time="$seconds" -rss_limit_mb=4096 -max_len=65536
