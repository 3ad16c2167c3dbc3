#!/usr/bin/env bash
# PyBullet for the reference shaking trial only (tools/pybullet_reference/): a virtual
# environment at ~/.cache/ngdf/pybullet-venv with the original work's simulator from PyPI
# (pybullet 3.2.7: its wheel carries pybullet_data, whose franka_panda URDF the reference uses).
# Nothing in the toolkit needs it.
set -euo pipefail
venv="${NGDF_PYBULLET_VENV:-$HOME/.cache/ngdf/pybullet-venv}"
if [[ ! -x "$venv/bin/python" ]]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet "pybullet==3.2.7" "numpy<3" "pyarrow>=15"
"$venv/bin/python" -c "import pybullet, pybullet_data; print('pybullet', pybullet.getAPIVersion(), 'data', pybullet_data.getDataPath())"
