#!/usr/bin/env bash
# Sets everything up (.venv, the bridgerecon_rs extension, the release CLI) and runs
# the demo end to end on an embedded default: a synthetic cable-stayed truss bridge.
#   1. synth: a procedural bridge + simulated UAV photogrammetry, written as a COLMAP
#      workspace (images/, sparse/0/, dense/fused.ply) with ground truth in labels/;
#   2. info: what the workspace holds;
#   3. export: the ground-truth parse tree → model.glb, components.csv, viewer.html;
#   4. eval: Chamfer of the dense photogrammetry cloud and of the component model
#      against the ground-truth surface.
# (`reconstruct` — photographs → parse tree — is not built yet; when it is, it replaces
# step 3's ground-truth tree with the reconstructed one.)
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
echo "== export the ground-truth tree"
"$cli" export "$ws/labels/tree.json" --obb "$ws/labels/obb.json" --out "$out/model" --formats glb,csv,html
echo "== eval: dense photogrammetry cloud vs ground truth"
"$cli" eval "$ws/dense/fused.ply" "$ws/labels/gt_points.ply"
echo "== eval: component model (model.glb, 300k surface samples) vs ground truth"
"$cli" eval "$out/model/model.glb" "$ws/labels/gt_points.ply" --samples 300000
echo
echo "model:  $out/model/model.glb"
echo "viewer: $out/model/viewer.html (open in a browser; self-contained)"
