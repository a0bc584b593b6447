#!/usr/bin/env bash
# Sets everything up (.venv, the bridgerecon_rs extension, the release CLI) and runs
# the demo end to end on an embedded default: a synthetic cable-stayed bridge.
#   1. synth: a procedural bridge + simulated UAV photogrammetry, written as a COLMAP
#      workspace (images/, sparse/0/, dense/fused.ply) with ground truth in labels/;
#   2. info: what the workspace holds;
#   3. reconstruct it with the shipped model bundle (models/default) → model.glb,
#      tree.json, components.csv, viewer.html, report.json;
#   4. eval: the reconstructed model against the ground-truth surface, and the
#      paper-style table (dense cloud, [Poisson if open3d is installed], bridgerecon,
#      ground truth) for this bridge.
# Without models/default it exports the ground-truth tree instead of reconstructing.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup-env.sh
cli=target/release/bridgerecon-cli
out=${1:-demo-out}
ws="$out/sample_000000"
echo "== synth: one demo bridge into $out"
"$cli" synth --out "$out" --count 1 --seed 2026 --preset demo
echo "== info"
"$cli" info "$ws"
if [ -f models/default/manifest.json ]; then
  echo "== reconstruct with models/default"
  "$cli" reconstruct "$ws" --out "$out/model" --model models/default
  echo "== eval: reconstructed model (model.glb, 300k surface samples) vs ground truth"
  "$cli" eval "$out/model/model.glb" "$ws/labels/gt_points.ply" --samples 300000
  echo "== the paper's table for this bridge"
  .venv/bin/python bench/paper_table.py --count 1 --seed 2026 --preset demo --data "$out" \
      --model models/default --out "$out/table" 2>/dev/null
else
  echo "== no models/default: exporting the ground-truth tree instead of reconstructing"
  "$cli" export "$ws/labels/tree.json" --obb "$ws/labels/obb.json" --out "$out/model" --formats glb,csv,html
  echo "== eval: dense photogrammetry cloud vs ground truth"
  "$cli" eval "$ws/dense/fused.ply" "$ws/labels/gt_points.ply"
  echo "== eval: component model (model.glb, 300k surface samples) vs ground truth"
  "$cli" eval "$out/model/model.glb" "$ws/labels/gt_points.ply" --samples 300000
fi
echo
echo "model:  $out/model/model.glb"
echo "viewer: $out/model/viewer.html (open in a browser; self-contained)"
