#!/usr/bin/env bash
# Builds everything and runs every test: cargo tests of the workspace + pytest.
# Slow checks are skipped here; run them with: ./scripts/test.sh --slow
set -euo pipefail
cd "$(dirname "$0")/.."
slow=()
[ "${1:-}" = "--slow" ] && slow=(--runslow)
./scripts/setup-env.sh
for deps in scripts/test-deps-*.sh; do
  [ -e "$deps" ] && bash "$deps"
done
# No incremental state for a one-shot build (it is ~1 GB of target/debug).
export CARGO_INCREMENTAL=${CARGO_INCREMENTAL:-0}
echo "== cargo test --workspace"
cargo test --workspace -q
echo "== pytest"
cd py && ../.venv/bin/python -m pytest -q "${slow[@]}"
