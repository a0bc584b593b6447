#!/usr/bin/env bash
# Project-local set-up, idempotent and fast on a second run:
#   - .venv/ with the Python dependencies (py/requirements-dev.txt, and
#     py/requirements-train.txt: torch, onnx, onnxruntime — the ONNX Runtime library
#     that bridgerecon-cli loads comes from that wheel),
#   - the bridgerecon_rs extension built by maturin (release) into the venv,
#   - the release build of bridgerecon-cli (target/release/bridgerecon-cli).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null 2>&1 || PY=python3
if [ ! -x .venv/bin/python ]; then
  echo "== creating .venv with $PY"
  "$PY" -m venv .venv
fi
stamp=.venv/.requirements.sha256
reqs=(py/requirements-dev.txt)
[ -f py/requirements-train.txt ] && reqs+=(py/requirements-train.txt)
want=$(cat "${reqs[@]}" | sha256sum | cut -d' ' -f1)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "== installing Python dependencies"
  .venv/bin/python -m pip install -q --no-cache-dir --upgrade pip
  # --no-cache-dir: torch and its CUDA wheels are ~3 GB; a second copy in
  # ~/.cache/pip is disk a fresh machine may not have.
  for r in "${reqs[@]}"; do .venv/bin/python -m pip install -q --no-cache-dir -r "$r"; done
  echo "$want" > "$stamp"
fi
echo "== building bridgerecon-cli (release)"
cargo build --release -q -p bridgerecon-cli
echo "== building the bridgerecon_rs extension (maturin, release)"
(cd py && ../.venv/bin/maturin develop --release -q 2>&1 | grep -vE "^(Ignoring|Requirement already)" || true)
.venv/bin/python -c "import bridgerecon_rs, bridgerecon" || { echo "error: the extension did not build; see the output above" >&2; exit 1; }
