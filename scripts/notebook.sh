#!/usr/bin/env bash
# Runs the notebooks (notebooks/NAME.ipynb for each NAME given; default: all three)
# headless: evcxr's Jupyter kernel (cargo install, ~7 min the first
# time), Jupyter and nbconvert (PyPI, in ~/.cache/ngdf/jupyter-venv), the kernel registered with
# the MuJoCo paths it needs (evcxr builds in a temporary folder, where .cargo/config.toml is not
# read), then `jupyter nbconvert --execute`. Output: runs/notebooks/NAME.ipynb. The kernel's
# first build of the toolkit takes over 20 minutes on 2 cores; with evcxr's cache warm, ~3.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
scripts/setup-mujoco.sh
root=$(pwd)
venv="${NGDF_JUPYTER_VENV:-$HOME/.cache/ngdf/jupyter-venv}"
if ! command -v evcxr_jupyter >/dev/null 2>&1; then
  cargo install --locked evcxr_jupyter@0.22.0
fi
if [[ ! -x "$venv/bin/jupyter" ]]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet "jupyter==1.1.1" "nbconvert==7.17.2" "ipykernel==7.4.0"
fi
export PATH="$venv/bin:$HOME/.cargo/bin:$PATH"
evcxr_jupyter --install >/dev/null
kernel=$(jupyter kernelspec list --json | python3 -c "import json, sys; print(json.load(sys.stdin)['kernelspecs']['rust']['resource_dir'])")/kernel.json
python3 - "$kernel" "$root/.mujoco/lib" <<'PY'
import json, sys
path, lib = sys.argv[1], sys.argv[2]
k = json.load(open(path))
k["env"] = {"MUJOCO_DYNAMIC_LINK_DIR": lib, "LD_LIBRARY_PATH": lib}
json.dump(k, open(path, "w"), indent=1)
PY
mkdir -p runs/notebooks
cd notebooks
names=("$@")
[[ ${#names[@]} -gt 0 ]] || names=(pipeline planning shape_conditioning)
for name in "${names[@]}"; do
  jupyter nbconvert --to notebook --execute --ExecutePreprocessor.timeout=3600 \
    --output "$root/runs/notebooks/$name.ipynb" "$name.ipynb"
  echo "executed: runs/notebooks/$name.ipynb"
done
