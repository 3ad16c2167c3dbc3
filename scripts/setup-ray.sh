#!/usr/bin/env bash
# Ray (PyPI `ray`) for the Ray executor of `ngdf jobs` (tools/cluster/ray_run.py): a virtual
# environment at ~/.cache/ngdf/ray-venv (NGDF_RAY_VENV overrides). Prints the venv's bin folder.
set -euo pipefail
venv="${NGDF_RAY_VENV:-$HOME/.cache/ngdf/ray-venv}"
if [[ ! -x "$venv/bin/python" ]]; then
  python3 -m venv "$venv"
fi
if ! "$venv/bin/python" -c "import ray, sys; sys.exit(ray.__version__ != '2.61.0')" 2>/dev/null; then
  "$venv/bin/pip" install --quiet "ray==2.61.0" >&2
fi
echo "$venv/bin"
