"""ONNX bundle: manifest per docs/model-bundle.md, sha256, parity with torch, ORT decoding."""

import hashlib
import json
import re

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("onnxruntime")

from bridgerecon import data
from bridgerecon.evaluate import OrtHeads, TorchHeads, decode, evaluate_samples
from bridgerecon.models import NETWORK_NAMES, BridgeNet
from bridgerecon.onnx_export import check_parity, export_bundle
from nn_helpers import tiny_config


@pytest.fixture(scope="module")
def bundle(tmp_path_factory):
    cfg = tiny_config()
    torch.manual_seed(0)
    net = BridgeNet(cfg.model).eval()
    out = tmp_path_factory.mktemp("bundle") / "tiny"
    export_bundle(net, cfg, out, networks=NETWORK_NAMES, metrics={"x": 1.0})
    return cfg, net, out



def _reconstruct_tiny(bundle, tmp_path):
    """A small synthetic workspace (test bridge 5) reconstructed with `bundle` (the
    classical box, no fit or search): Rust runs the bundle's networks and decodes a
    tree. Returns the workspace."""
    import bridgerecon_rs as rs

    ws = tmp_path / "ws"
    rs.synth_write_sample(str(ws), 5, preset="test", image_size=(96, 72), views=4,
                          dense_samples=20000, sparse_points=1500, tower_resolution=8)
    rep = rs.reconstruct(str(ws), str(tmp_path / "rec"), model=str(bundle), obb="classical",
                         fit=False, search=False, compare_boxes=False)
    assert rep["counts"]["tree_nodes"] >= 1
    return ws

def test_manifest_follows_the_contract(bundle):
    _, _, out = bundle
    man = json.loads((out / "manifest.json").read_text())
    assert man["format"] == "bridgerecon-model" and man["version"] == 1 and man["name"] == "tiny"
    assert set(man["inputs"]) == {
        "view_size",
        "num_views",
        "num_points",
        "bird_size",
        "bird_channels",
        "code_dim",
        "occupancy_resolution",
    }
    assert man["inputs"]["occupancy_resolution"] == 8 and man["inputs"]["code_dim"] == 128
    assert set(man["networks"]) == set(NETWORK_NAMES)
    for e in man["networks"].values():
        assert hashlib.sha256((out / e["file"]).read_bytes()).hexdigest() == e["sha256"]
    assert man["config"]["model"]["view_size"] == 16
    assert man["metrics"]["test"] == {"x": 1.0}
    assert {"generator", "preset", "seed", "count"} <= set(man["training_data"])


def test_onnx_parity_every_head(bundle):
    cfg, net, out = bundle
    diffs = check_parity(net, cfg, out)
    assert len(diffs) == 13  # every output of every network
    assert max(diffs.values()) < 1e-4, diffs


def test_ort_decoding_equals_torch_decoding(bundle):
    _, net, out = bundle
    codes = np.random.default_rng(0).normal(size=(3, 128)).astype(np.float32)
    a = decode(TorchHeads(net), codes, max_depth=12)
    b = decode(OrtHeads(out), codes, max_depth=12)
    for x, y in zip(a, b):
        assert x["truncated"] == y["truncated"]
        assert json.dumps(x["root"])[:40] == json.dumps(y["root"])[:40]


def test_evaluate_reports_the_metrics(bundle):
    cfg, _, out = bundle
    samples = [s for s in (data.make_sample(k, cfg) for k in (7, 8, 9)) if s is not None][:2]
    m = evaluate_samples(OrtHeads(out), samples, surface_points=2000)
    for k in (
        "node_type_accuracy",
        "exact_structure_rate",
        "component_count_within_2pct_rate",
        "chamfer_over_height_mean",
        "data_size_mean",
        "bridges",
    ):
        assert k in m
    assert m["bridges"] == len(samples)
    # every bridge under its generator family (read from the generator's parameters)
    import bridgerecon_rs as rs

    for r in m["per_bridge"]:
        d = rs.synth_training_sample(r["seed"], size=8, views=(2, 2), points=(8, 8),
                                     dense_samples=100, tower_resolution=8, preset="train")
        assert r["family"] == json.loads(d["params_json"])["family"]
    fams = m["by_family"]
    assert sum(f["bridges"] for f in fams.values()) == len(samples)
    for name, f in fams.items():
        mine = [r for r in m["per_bridge"] if r["family"] == name]
        assert f["bridges"] == len(mine)
        assert f["truncated"] == sum(r["truncated"] for r in mine)


def test_a_true_tree_fitted_to_its_own_cloud_keeps_its_count_and_stays_close(bundle):
    """The evaluation's fit (``evaluate._fitted``, what ``--fit-points`` runs) on a
    sample's true tree, its rows kept: the fit's cost never rises, the count stays
    within 2 % and the Chamfer / height near the truth's sampling floor."""
    import tempfile
    from pathlib import Path

    import bridgerecon_rs as rs
    from bridgerecon.evaluate import _fitted, _surface

    cfg, _, out = bundle
    s = data.make_sample(7, cfg)
    data.add_fit_clouds([s], cfg, 3000)
    assert s["fit_cloud"].shape == (3000, 3)
    # its translations kept, as the evaluation keeps the rows read from the cloud
    # (free, the fit halves this sparse cloud's panel row: 8 panels become 11)
    rows, stack = [], [("", json.loads(s["tree_json"])["root"])]
    while stack:
        path, n = stack.pop()
        if n[0] == "split":
            stack += [(f"{path}/0", n[1]), (f"{path}/1", n[2])]
        elif n[0] == "similar":
            rows += [path or "/"] if n[2]["type"] != "reflect" else []
            stack.append((f"{path}/s", n[1]))
    assert rows
    r = _fitted(s["tree_json"], s, 4000, 60, 100000, rows)
    assert r["cost_after"] <= r["cost_before"]
    assert r["evaluations"] <= 60 + 8 and r["cloud_points"] <= 3000
    assert abs(r["count_rel_error"]) <= 0.02 and r["structure_match"]
    with tempfile.TemporaryDirectory() as tmp:  # two samplings of the truth
        floor = rs.chamfer(_surface(s["tree_json"], 4000, 1, Path(tmp)),
                           _surface(s["tree_json"], 4000, 2, Path(tmp)))["chamfer"]
    assert r["chamfer_over_height"] < 2 * floor, (r["chamfer_over_height"], floor)
    m = evaluate_samples(OrtHeads(out), [s], surface_points=2000, fit_evaluations=20)
    fitted = m["fitted"]
    assert fitted is None or fitted["bridges"] == 1  # the tiny net's tree may be too big


def test_sha256_mismatch_is_refused(bundle, tmp_path):
    import shutil

    _, _, out = bundle
    dst = tmp_path / "b"
    shutil.copytree(out, dst)
    with open(dst / "split.onnx", "ab") as f:
        f.write(b"\0")
    with pytest.raises(ValueError, match="sha256"):
        OrtHeads(dst)


def test_probe_encoder_exports_and_runs_in_reconstruct(tmp_path):
    """A model with probes and profile (model.probe_points > 0): its manifest says so,
    ONNX matches torch with the two extra encoder inputs, a training sample carries
    them in roi's layout, and the Rust pipeline feeds them to the encoder."""
    import bridgerecon_rs as rs

    cfg = tiny_config()
    cfg.model.probe_points = 16
    cfg.model.probe_widths = [8, 16]
    cfg.model.attribute_head = 1
    torch.manual_seed(1)
    net = BridgeNet(cfg.model).eval()
    with torch.no_grad():  # random copy counts would expand past the component limit
        net.similar.net[-1].weight.zero_()
    out = tmp_path / "probes"
    man = export_bundle(net, cfg, out)
    assert man["inputs"]["probe_points"] == 16
    assert "attributes" not in man["networks"]  # the attribute head is inside the encoder
    diffs = check_parity(net, cfg, out)
    assert max(diffs.values()) < 1e-4, diffs
    s = data.make_sample(3, cfg)
    assert s["probes"].shape == (4, 16, 3) and s["profile"].shape == (32, 64)
    # the training crop is the box enlarged by 2 %
    assert np.abs(s["probes"]).max() <= 1.02 + 1e-6 and s["probes"].any()
    assert 0.0 <= s["profile"].min() and s["profile"].max() == 1.0
    assert (s["attributes"] >= 0).all()
    # the torch encoder refuses to run without them
    b = data.collate([s])
    with pytest.raises(ValueError, match="probes"):
        net.encoder(b["views"], b["points"])
    ws = _reconstruct_tiny(out, tmp_path)
    # a bundle that says it takes probes but whose encoder does not is refused by name
    plain = tmp_path / "plain"
    export_bundle(BridgeNet(tiny_config().model).eval(), tiny_config(), plain)
    m = json.loads((plain / "manifest.json").read_text())
    m["inputs"]["probe_points"] = 16
    (plain / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(Exception, match="probes"):
        rs.reconstruct(str(ws), str(tmp_path / "rec2"), model=str(plain), obb="classical",
                       fit=False, search=False)


def test_strip_encoder_exports_and_runs_in_reconstruct(tmp_path):
    """A model with the deck strip (model.deck_strip = 1 beside the probes): its manifest
    says so, ONNX matches torch with the strip as the encoder's fifth input, a training
    sample carries it in roi's layout, the Rust pipeline feeds it to the encoder, and a
    manifest that claims a strip its encoder lacks is refused by name."""
    import bridgerecon_rs as rs

    cfg = tiny_config()
    cfg.model.probe_points = 16
    cfg.model.probe_widths = [8, 16]
    cfg.model.attribute_head = 1
    cfg.model.deck_strip = 1
    torch.manual_seed(2)
    net = BridgeNet(cfg.model).eval()
    with torch.no_grad():  # random copy counts would expand past the component limit
        net.similar.net[-1].weight.zero_()
    out = tmp_path / "strip"
    man = export_bundle(net, cfg, out)
    assert man["inputs"]["deck_strip"] is True
    diffs = check_parity(net, cfg, out)
    assert max(diffs.values()) < 1e-4, diffs
    s = data.make_sample(3, cfg)
    assert s["strip"].shape == (96, 512) and s["strip"].dtype == np.float32
    assert 0.0 <= s["strip"].min() and s["strip"].max() == 1.0
    # the elevation and both plans hold the deck
    assert all(s["strip"][32 * k : 32 * k + 32].any() for k in range(3))
    b = data.collate([s])
    assert b["strip"].shape == (1, 96, 512)
    with pytest.raises(ValueError, match="strip"):
        net.encoder(b["views"], b["points"], b["probes"], b["profile"])
    ws = _reconstruct_tiny(out, tmp_path)
    # the probe bundle without a strip, its manifest claiming one
    cfg.model.deck_strip = 0
    plain = tmp_path / "plain"
    export_bundle(BridgeNet(cfg.model).eval(), cfg, plain)
    m = json.loads((plain / "manifest.json").read_text())
    m["inputs"]["deck_strip"] = True
    (plain / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(Exception, match="strip"):
        rs.reconstruct(str(ws), str(tmp_path / "rec2"), model=str(plain), obb="classical",
                       fit=False, search=False)


def test_bundle_takes_the_box_networks_of_another_bundle(bundle, tmp_path):
    """``bundle --box-from``: retrained tree networks beside an existing bundle's box
    networks; the box files are copied byte for byte with their manifest entries, the
    tree networks are the checkpoint's, and a tampered source is refused."""
    import shutil

    import onnxruntime as ort
    from bridgerecon.cli import main

    cfg, _, src = bundle
    torch.manual_seed(5)  # other weights than the source bundle's
    net = BridgeNet(cfg.model).eval()
    ck = tmp_path / "best.pt"
    torch.save({"model": net.state_dict(), "config": cfg.to_dict(), "epoch": 0}, ck)
    out = tmp_path / "out"
    assert main(["bundle", "--checkpoint", str(ck), "--box-from", str(src), "--out", str(out)]) == 0
    man = json.loads((out / "manifest.json").read_text())
    old = json.loads((src / "manifest.json").read_text())
    assert set(man["networks"]) == set(NETWORK_NAMES)
    for n, e in man["networks"].items():
        assert hashlib.sha256((out / e["file"]).read_bytes()).hexdigest() == e["sha256"]
    for n in ("obb_bird", "obb_front"):
        assert (out / f"{n}.onnx").read_bytes() == (src / f"{n}.onnx").read_bytes()
        assert man["networks"][n] == old["networks"][n]
    assert man["networks"]["split"]["sha256"] != old["networks"]["split"]["sha256"]
    assert man["normalisation"]["box_views"] == old["normalisation"]["box_views"]
    # the tree networks in the bundle are the checkpoint's
    x = np.random.default_rng(0).normal(size=(2, 128)).astype(np.float32)
    sess = ort.InferenceSession(str(out / "node_cls.onnx"), providers=["CPUExecutionProvider"])
    got = sess.run(None, {sess.get_inputs()[0].name: x})[0]
    with torch.no_grad():
        want = net.node_cls(torch.from_numpy(x)).numpy()
    assert np.abs(got - want).max() < 1e-4
    bad = tmp_path / "bad"
    shutil.copytree(src, bad)
    with open(bad / "obb_front.onnx", "ab") as f:
        f.write(b"\0")
    with pytest.raises(SystemExit, match="sha256"):
        main(["bundle", "--checkpoint", str(ck), "--box-from", str(bad), "--out", str(tmp_path / "o2")])
    assert not (tmp_path / "o2" / "manifest.json").exists()


def test_a_bundle_reads_back_into_the_weights_it_was_exported_from(tmp_path):
    """load_bundle: the tree networks of a bundle (probes, strip with its spectrum and
    the attribute head with counts, a node classifier reading the root code through a
    standardisation: every kind of layer the exporter folds, transposes or renames; the
    fresh PReLU slopes, all 0.25, share one initializer through Identity nodes) come
    back from the ONNX files alone as the very tensors that were exported, and the read-back
    model matches onnxruntime; the checkpoint command writes them for train --init."""
    from bridgerecon import cli
    from bridgerecon.onnx_export import load_bundle

    cfg = tiny_config()
    cfg.model.probe_points = 16
    cfg.model.probe_widths = [8, 16]
    cfg.model.attribute_head = 1
    cfg.model.deck_strip = 1
    cfg.model.attribute_counts = 1
    cfg.model.strip_spectrum = 1
    cfg.model.node_cls_root = 1
    cfg.model.node_cls_norm = 1
    torch.manual_seed(3)
    net = BridgeNet(cfg.model).eval()
    with torch.no_grad():  # a standardisation unlike the identity
        net.node_cls.norm.running_mean.uniform_(-0.5, 0.5)
        net.node_cls.norm.running_var.uniform_(0.5, 2.0)
    out = tmp_path / "b"
    export_bundle(net, cfg, out)
    got, gcfg, diffs = load_bundle(out)
    assert gcfg.to_dict() == cfg.to_dict()
    assert max(diffs.values()) < 1e-4 and len(diffs) == 11  # every tree output
    want = net.state_dict()
    for k, v in got.state_dict().items():
        if not k.startswith("obb_"):
            assert torch.equal(v, want[k]), k
    ck = tmp_path / "x" / "model.pt"
    assert cli.main(["checkpoint", "--bundle", str(out), "--out", str(ck)]) == 0
    saved = torch.load(ck, weights_only=False)
    assert saved["config"] == cfg.to_dict()
    assert torch.equal(saved["model"]["encoder.strip.fc.0.weight"], want["encoder.strip.fc.0.weight"])
    assert not (tmp_path / "x" / "model.pt.tmp").exists()


def test_a_bundle_of_another_graph_is_refused_by_name(bundle, tmp_path):
    """A manifest whose config is not the one its ONNX files were exported with (here a
    wider split head claimed): load_bundle says which file and does not guess."""
    from bridgerecon.onnx_export import load_bundle

    _, _, out = bundle
    bad = tmp_path / "bad"
    bad.mkdir()
    for f in out.iterdir():
        (bad / f.name).write_bytes(f.read_bytes())
    m = json.loads((bad / "manifest.json").read_text())
    m["config"]["model"]["split_hidden"] = 40
    (bad / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(ValueError, match=r"split\.onnx"):
        load_bundle(bad)
    with pytest.raises(ValueError, match="manifest.json: no such file"):
        load_bundle(tmp_path / "nowhere")


def test_the_shipped_bundle_reads_back_within_the_parity_tolerance():
    """models/default, which ships no torch weights, reads back into torch: every tree
    output within 1e-4 of onnxruntime on random inputs (the fine-tuning start)."""
    from pathlib import Path

    from bridgerecon.onnx_export import load_bundle

    shipped = Path(__file__).resolve().parents[2] / "models" / "default"
    _, cfg, diffs = load_bundle(shipped)
    assert cfg.name == json.loads((shipped / "manifest.json").read_text())["config"]["name"]
    assert len(diffs) == 11 and max(diffs.values()) < 1e-4, diffs


def test_a_node_classifier_that_reads_the_root_code_exports_and_runs_in_reconstruct(tmp_path):
    """model.node_cls_root: node_cls reads the tree's root code beside the node's (and
    with model.node_cls_norm, both through a batch norm first). Its
    manifest says so, ONNX matches torch with "root" as node_cls's second input,
    onnxruntime decodes the trees torch does (and the root code changes them), the Rust
    pipeline feeds the root code, and a manifest that hides the input is refused by
    name."""
    import bridgerecon_rs as rs

    cfg = tiny_config()
    cfg.model.node_cls_root = 1
    cfg.model.node_cls_norm = 1  # its input standardised by a batch norm
    torch.manual_seed(4)
    net = BridgeNet(cfg.model).eval()
    with torch.no_grad():  # random copy counts would expand past the component limit
        net.similar.net[-1].weight.zero_()
        # running statistics unlike the identity
        net.node_cls.norm.running_mean.uniform_(-0.5, 0.5)
        net.node_cls.norm.running_var.uniform_(0.5, 2.0)
    out = tmp_path / "root"
    man = export_bundle(net, cfg, out)
    assert man["inputs"]["node_cls_root"] is True
    diffs = check_parity(net, cfg, out)
    assert max(diffs.values()) < 1e-4, diffs
    codes = np.random.default_rng(1).normal(size=(4, 128)).astype(np.float32)
    a = decode(TorchHeads(net), codes, max_depth=12)
    b = decode(OrtHeads(out), codes, max_depth=12)
    # the same trees (numbers apart: onnxruntime's float sums differ in the last bits)
    def shape_of(t):
        return re.sub(r"-?\d+\.\d+(e-?\d+)?", "x", json.dumps(t["root"]))

    assert [shape_of(x) for x in a] == [shape_of(y) for y in b]
    # the classifier's verdict on the same node codes moves with the root codes
    node = torch.from_numpy(np.repeat(codes[:1], 64, 0))
    roots = torch.from_numpy(np.random.default_rng(2).normal(size=(64, 128)).astype(np.float32) * 4)
    with torch.no_grad():
        assert len(set(net.node_cls(node, roots).argmax(1).tolist())) > 1
        with pytest.raises(ValueError, match="root code"):
            net.node_cls(node)
    ws = _reconstruct_tiny(out, tmp_path)
    m = json.loads((out / "manifest.json").read_text())
    del m["inputs"]["node_cls_root"]
    (out / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(Exception, match="root"):
        rs.reconstruct(str(ws), str(tmp_path / "rec2"), model=str(out), obb="classical",
                       fit=False, search=False)
