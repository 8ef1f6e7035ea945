#!/usr/bin/env bash
# The wheels experiments/gpu_check.sh installs on a GPU machine without network access: the app's packages that a
# CUDA machine's Python usually lacks (Hydra, OmegaConf and its parser runtime) and pytorch_mppi (the benchmark's
# peer) with what it imports. Downloaded here into .whl/ (default; or the folder given as $1), for CPython 3.12
# on x86-64 Linux; a package PyPI has as a source archive only (antlr4-python3-runtime) is built into a wheel.
# Not included: torch, numpy, scipy, pytest, hypothesis (expected on the machine), rerun-sdk (large; the check
# runs with recording.enabled=false, which never imports it) and pytorch-kinematics (the URDF arms only).
#
#   bash experiments/gpu_wheels.sh            # then carry .whl/ with the checkout
set -euo pipefail
cd "$(dirname "$0")/.."
DEST=${1:-.whl}
PY=${PY:-python3}
mkdir -p "$DEST"
PACKAGES=(
  hydra-core==1.3.8
  omegaconf==2.3.1
  pytorch-mppi==0.9.1
  arm-pytorch-utilities==0.5.0
  pytorch-seed==0.2.0
)
for spec in "${PACKAGES[@]}"; do
  "$PY" -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
    --platform manylinux_2_28_x86_64 --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 \
    --platform any -d "$DEST" "$spec"
done
# pure Python, published as a source archive only
"$PY" -m pip wheel -q --no-deps --no-build-isolation -w "$DEST" antlr4-python3-runtime==4.9.3 \
  || "$PY" -m pip wheel -q --no-deps -w "$DEST" antlr4-python3-runtime==4.9.3
ls -l "$DEST"
du -ch "$DEST"/*.whl | tail -n 1
