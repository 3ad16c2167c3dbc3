#!/usr/bin/env bash
# PyTorch for one benchmark only (benches/train_step.rs compares candle's train step with it):
# a virtual environment at ~/.cache/ngdf/torch-venv with torch from PyPI. Nothing else needs it,
# and the bench says so and carries on where it is missing. PyPI's Linux wheel brings CUDA
# libraries along (about 5 GiB); the bench runs it on the CPU.
set -euo pipefail
venv="${NGDF_TORCH_VENV:-$HOME/.cache/ngdf/torch-venv}"
if [[ ! -x "$venv/bin/python" ]]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet "torch==2.15.0" numpy
"$venv/bin/python" -c "import torch; print('torch', torch.__version__, 'in', '$venv')"
