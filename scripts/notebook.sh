#!/usr/bin/env bash
# Executes the notebooks headless and saves each WITH its outputs in place (notebooks/NAME.ipynb
# for each NAME given; default: all of them), as they are committed:
#
#   scripts/notebook.sh [NAME ...]
#
# Set-up on first use (idempotent): MuJoCo (scripts/setup-mujoco.sh), evcxr's Jupyter kernel
# (`cargo install`, ~15 min the first time on 2 cores), Jupyter and nbconvert (PyPI, in a venv
# under ~/.cache/ngdf/jupyter-venv). The kernel is registered INSIDE that venv under its own name,
# `ngdf-rust`, with the MuJoCo paths it needs (evcxr builds in a temporary folder, where
# .cargo/config.toml is not read): a Rust kernel of your own (`evcxr_jupyter --install`'s `rust`)
# is never touched. The notebooks build the toolkit optimised (`:opt 2`) with evcxr's compile
# cache (`:cache`, in ~/.cache/evcxr): the first run builds the stack (~25 min on 2 cores),
# later ones reuse it. Heavy artifacts the notebooks read (committed results, the encoder) are
# named in their cells with the command that made them.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
scripts/setup-mujoco.sh
root=$(pwd)
venv="${NGDF_JUPYTER_VENV:-$HOME/.cache/ngdf/jupyter-venv}"
if ! command -v evcxr_jupyter > /dev/null 2>&1 && [[ ! -x "$HOME/.cargo/bin/evcxr_jupyter" ]]; then
    cargo install --locked evcxr_jupyter@0.22.0
fi
evcxr=$(command -v evcxr_jupyter || echo "$HOME/.cargo/bin/evcxr_jupyter")
if [[ ! -x "$venv/bin/jupyter" ]]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet "jupyter==1.1.1" "nbconvert==7.17.2" "ipykernel==7.4.0"
fi
kernel_dir="$venv/share/jupyter/kernels/ngdf-rust"
mkdir -p "$kernel_dir"
"$venv/bin/python" - "$kernel_dir/kernel.json" "$evcxr" "$root/.mujoco/lib" << 'PY'
import json, sys
path, evcxr, lib = sys.argv[1:]
json.dump({
    "argv": [evcxr, "--control_file", "{connection_file}"],
    "display_name": "Rust (ngdf-rs notebooks)",
    "language": "rust",
    "interrupt_mode": "message",
    "env": {"MUJOCO_DYNAMIC_LINK_DIR": lib, "LD_LIBRARY_PATH": lib},
}, open(path, "w"), indent=1)
PY
names=("$@")
[[ ${#names[@]} -gt 0 ]] || names=(pipeline planning shape_conditioning realworld)
for name in "${names[@]}"; do
    nb="$root/notebooks/$name.ipynb"
    [[ -f "$nb" ]] || { echo "notebook: no notebook at $nb" >&2; exit 1; }
    began=$(date +%s)
    # Executed into a temporary file, then moved over the notebook: a failed or killed run
    # leaves the committed one as it was.
    tmp="$root/notebooks/.$name.executing.ipynb"
    (cd notebooks && "$venv/bin/jupyter" nbconvert --to notebook --execute \
        --ExecutePreprocessor.kernel_name=ngdf-rust --ExecutePreprocessor.timeout=3600 \
        --output "$tmp" "$name.ipynb")
    # The saved notebook names the usual `rust` kernel (evcxr's own), not this script's.
    "$venv/bin/python" - "$tmp" << 'PY'
import json, sys
nb = json.load(open(sys.argv[1]))
nb["metadata"]["kernelspec"] = {"display_name": "Rust", "language": "rust", "name": "rust"}
json.dump(nb, open(sys.argv[1], "w"), indent=1, ensure_ascii=False)
open(sys.argv[1], "a").write("\n")
PY
    mv "$tmp" "$nb"
    echo "executed: notebooks/$name.ipynb in $(($(date +%s) - began)) s"
done
