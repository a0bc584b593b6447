"""The user-facing `bridgerecon` package wraps the same Rust pipeline."""

import json
from pathlib import Path

import bridgerecon
import bridgerecon_rs as br
import pytest

TINY = Path(__file__).resolve().parents[2] / "crates" / "nn" / "tests" / "data" / "tiny"


def test_reconstruct_wrapper_runs_the_rust_pipeline(tmp_path):
    ws = tmp_path / "ws"
    br.synth_write_sample(str(ws), 5, preset="test", image_size=(96, 72), views=6,
                          dense_samples=20_000, sparse_points=400)
    out = tmp_path / "out"
    rep = bridgerecon.reconstruct(ws, out, model=TINY, obb="classical")
    assert rep["obb_source"] == "classical"
    on_disk = json.loads((out / "report.json").read_text())
    assert on_disk["files"] == rep["files"]
    for f in ["model.glb", "tree.json", "components.csv", "viewer.html", "report.json"]:
        assert (out / f).is_file()


def test_reconstruct_wrapper_reports_a_missing_workspace(tmp_path):
    with pytest.raises(br.BridgeReconError, match="nope"):
        bridgerecon.reconstruct(tmp_path / "nope", tmp_path / "out", model=TINY)
    assert not (tmp_path / "out").exists()
