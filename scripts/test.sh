#!/usr/bin/env bash
# The test command: provisions MuJoCo, then formatting, lints and the whole test suite,
# all in the one optimised profile that the demo and the benches use too.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

for tool in rustfmt clippy; do
    if ! cargo "${tool/rustfmt/fmt}" --version >/dev/null 2>&1; then
        echo "test.sh: cargo ${tool/rustfmt/fmt} is missing: run \`rustup component add $tool\`" >&2
        exit 1
    fi
done

scripts/setup-mujoco.sh
echo "== cargo fmt --check"
cargo fmt --all --check
echo "== cargo clippy"
cargo clippy --release --locked --all-targets -- -D warnings
echo "== cargo test"
cargo test --release --locked
