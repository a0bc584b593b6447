"""Model bundles and the reconstruction from Python.

* the Rust ONNX runs (bridgerecon_rs.model_run) equal Python onnxruntime's on a
  random bundle written by tests/make_bundle.py,
* bundle checks name what does not match,
* reconstruct() on a tiny synthetic workspace writes every file, and nothing on failure.
"""

import importlib.util
import json
import shutil
import sys
from pathlib import Path

import bridgerecon_rs as br
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
ort = pytest.importorskip("onnxruntime")
pytest.importorskip("onnx")

_spec = importlib.util.spec_from_file_location("make_bundle", ROOT / "tests" / "make_bundle.py")
make_bundle_mod = importlib.util.module_from_spec(_spec)
sys.modules["make_bundle"] = make_bundle_mod
_spec.loader.exec_module(make_bundle_mod)

OUTPUTS = ["model.glb", "tree.json", "components.csv", "viewer.html", "report.json"]


@pytest.fixture(scope="module")
def bundle(tmp_path_factory):
    d = tmp_path_factory.mktemp("bundle")
    make_bundle_mod.make_bundle(d, seed=7, view_size=24, num_views=3, num_points=128,
                                bird_size=24, code_dim=32, occupancy_resolution=6)
    return d


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    d = tmp_path_factory.mktemp("ws") / "sample"
    br.synth_write_sample(str(d), 5, preset="test", image_size=(96, 72), views=6,
                          dense_samples=20000, sparse_points=1500, tower_resolution=16)
    return d


def _inputs(name, m, rng):
    i = m["inputs"]
    n = 5
    if name in ("obb_bird", "obb_front"):
        key = "bird" if name == "obb_bird" else "front"
        return {key: rng.random((2, i["bird_channels"], i["bird_size"], i["bird_size"]), dtype=np.float32)}
    if name == "encoder":
        s = i["view_size"]
        return {"views": rng.random((2, 4, 2, s, s), dtype=np.float32),
                "points": rng.standard_normal((2, 100, 3), dtype=np.float32)}
    return {"code": rng.standard_normal((n, i["code_dim"]), dtype=np.float32)}


def test_rust_runs_equal_python_onnxruntime(bundle):
    m = br.model_verify(str(bundle))
    rng = np.random.default_rng(0)
    for name, entry in m["networks"].items():
        feeds = _inputs(name, m, rng)
        sess = ort.InferenceSession(str(bundle / entry["file"]), providers=["CPUExecutionProvider"])
        want = dict(zip([o.name for o in sess.get_outputs()], sess.run(None, feeds)))
        got = br.model_run(str(bundle), name, feeds)
        assert set(got) == set(want), name
        for k, w in want.items():
            assert got[k].dtype == np.float32
            assert got[k].shape == w.shape, (name, k)
            np.testing.assert_allclose(got[k], w, rtol=1e-6, atol=1e-6, err_msg=f"{name}.{k}")


def test_bundle_checks_name_the_mismatch(bundle, tmp_path):
    b = tmp_path / "b"
    shutil.copytree(bundle, b)
    man = json.loads((b / "manifest.json").read_text())
    man["version"] = 9
    (b / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(br.FormatError, match=r"manifest\.json: version: .*got 9"):
        br.model_verify(str(b))
    shutil.copy(bundle / "manifest.json", b / "manifest.json")
    (b / "cuboid.onnx").write_bytes(b"changed")
    with pytest.raises(br.FormatError, match=r"cuboid\.onnx: networks\.cuboid\.sha256"):
        br.model_verify(str(b))
    (b / "cuboid.onnx").unlink()
    with pytest.raises(br.FormatError, match=r"cuboid\.onnx.*does not exist"):
        br.model_verify(str(b))
    with pytest.raises(br.FormatError, match="not a folder"):
        br.model_verify(str(tmp_path / "nowhere"))


def test_reconstruct_writes_every_file(bundle, workspace, tmp_path):
    out = tmp_path / "out"
    rep = br.reconstruct(str(workspace), str(out), model=str(bundle), obb="classical",
                         refine_length=False, refine_top=False)
    assert rep["obb_length"] is None and rep["obb_top"] is None
    for f in OUTPUTS:
        assert (out / f).stat().st_size > 0, f
    assert rep["counts"]["views"] == 3
    assert rep["counts"]["sampled_points"] == 128
    assert rep["obb_source"] == "classical"
    # the estimate was shrunk to its points (length and height), then turned by the
    # yaw change the report gives, within the search range
    est = rep["obb_estimated"]
    ref = rep["obb_refinement"]
    assert est is not None and ref is not None
    assert abs(ref["yaw_change"]) <= 0.06 + 1e-12
    cands = rep["box_candidates"]
    refined = [c for c in cands if c["refined"]]
    assert len(refined) == 1
    assert refined[0]["obb"][2] == pytest.approx(est[2] + ref["yaw_change"], abs=1e-12)
    assert refined[0]["obb"][4] == pytest.approx(ref["width_after"], abs=1e-9)
    assert all(c["obb"][k] <= est[k] + 1e-9 for c in cands for k in (3, 6))
    # with the yaw changed, the tightened box is tried too; the model closer to the
    # cloud (plain distance D) is the one written
    if ref["yaw_change"] != 0.0:
        assert len(cands) == 2 and cands[1]["obb"][2] == est[2]
    (kept,) = [c for c in cands if c["chosen"]]
    assert kept["plain"] == min(c["plain"] for c in cands)
    # the report's box (and tree.json's frame) is the refined one, whichever model
    # was kept (a tightened box's model is expressed in the refined box's frame)
    tree_obb = json.loads((out / "tree.json").read_text())["obb"]
    assert rep["obb"] == cands[0]["obb"] == [tree_obb[k] for k in ("tx", "ty", "rz", "dx", "dy", "tz", "dz")]
    # the kept box's fit went on from its screening fit; the search starts from there
    assert rep["fit"]["cost_after"] <= kept["cost"] + 1e-12
    assert rep["search"]["cost_before"] == rep["fit"]["cost_after"]
    # then a cuboid for each group of points the model leaves unexplained, kept only
    # where it brings the model closer (D falls); fill=False adds none
    fl = rep["fill"]
    assert fl["components_before"] == rep["search"]["components_after"]
    assert fl["components_after"] == rep["counts"]["components"]
    assert fl["components_after"] - fl["components_before"] == sum(p["accepted"] for p in fl["parts"])
    assert all(p["plain"] < fl["plain_before"] for p in fl["parts"] if p["accepted"])
    one = br.reconstruct(str(workspace), str(tmp_path / "one"), model=str(bundle), obb="classical",
                         compare_boxes=False, refine_length=False, fill=False, refine_top=False)
    assert [c["refined"] for c in one["box_candidates"]] == [True]
    assert one["fill"] is None
    assert one["obb"] == refined[0]["obb"]
    # grown along the bridge (by default): the same box, longer by what the report
    # says and moved along its axis by half the difference of the two ends
    long = br.reconstruct(str(workspace), str(tmp_path / "long"), model=str(bundle), obb="classical",
                          compare_boxes=False, refine_top=False)
    gr = long["obb_length"]
    b0, b1 = one["obb"], long["obb"]
    if gr is None:
        assert b1 == b0
    else:
        assert min(gr["grown"]) >= 0.0 and max(gr["grown"]) > 0.0
        assert b1[3] == pytest.approx(b0[3] + sum(gr["grown"]), abs=1e-6)
        shift = 0.5 * (gr["grown"][1] - gr["grown"][0])
        assert b1[0] == pytest.approx(b0[0] + np.cos(b0[2]) * shift, abs=1e-6)
        assert b1[1] == pytest.approx(b0[1] + np.sin(b0[2]) * shift, abs=1e-6)
        assert [b1[k] for k in (2, 4, 5, 6)] == [b0[k] for k in (2, 4, 5, 6)]
    stiff = br.reconstruct(str(workspace), str(tmp_path / "stiff"), model=str(bundle), obb="classical",
                           refine_box=False, refine_length=False, refine_top=False)
    assert stiff["obb_refinement"] is None and stiff["obb_estimated"] == est
    assert stiff["obb"][2] == est[2] and all(stiff["obb"][k] <= est[k] + 1e-9 for k in (3, 4, 6))
    loose = br.reconstruct(str(workspace), str(tmp_path / "loose"), model=str(bundle), obb="classical",
                           tighten=False, refine_box=False, refine_length=False, refine_top=False)
    assert loose["obb_estimated"] is None and np.allclose(loose["obb"], est, rtol=0, atol=1e-9)
    assert [s["stage"] for s in rep["stages"]] == [
        "open", "points", "roi", "views", "encode", "decode", "fit", "search", "fill",
        "assemble", "export"]
    on_disk = json.loads((out / "report.json").read_text())
    assert on_disk["counts"] == rep["counts"]
    tree = json.loads((out / "tree.json").read_text())
    assert "obb" in tree
    rows = (out / "components.csv").read_text().strip().splitlines()
    assert len(rows) == rep["counts"]["components"] + 1
    assert (out / "model.glb").read_bytes()[:4] == b"glTF"


def test_reconstruct_with_a_given_box(bundle, workspace, tmp_path):
    # synth's labels/obb.json as the box: the report and tree.json carry it exactly
    gt = json.loads((workspace / "labels" / "obb.json").read_text())
    want = [gt[k] for k in ("tx", "ty", "rz", "dx", "dy", "tz", "dz")]
    rep = br.reconstruct(str(workspace), str(tmp_path / "a"), model=str(bundle),
                         obb=str(workspace / "labels" / "obb.json"))
    assert rep["obb_source"] == "given"
    assert rep["obb_estimated"] is None  # a given box is used as given
    assert np.allclose(rep["obb"], want, rtol=0, atol=1e-9)
    arr = tmp_path / "box.json"
    arr.write_text(json.dumps(want))
    rep2 = br.reconstruct(str(workspace), str(tmp_path / "b"), model=str(bundle), obb=str(arr))
    assert rep2["obb"] == rep["obb"] and rep2["counts"] == rep["counts"]
    arr.write_text(json.dumps(want[:6]))
    with pytest.raises(br.InvalidInputError, match=r"box\.json: expected an object"):
        br.reconstruct(str(workspace), str(tmp_path / "c"), model=str(bundle), obb=str(arr))
    assert not (tmp_path / "c").exists()


def _chamfer_to_cloud(glb, cloud, seed=0):
    """Symmetric mean nearest distance between the model's surface (trimesh's reader
    and sampler) and the cloud, by scipy's KD-tree: a reference the fit does not use."""
    import trimesh
    from scipy.spatial import cKDTree
    mesh = trimesh.load(glb, force="mesh")
    samples, _ = trimesh.sample.sample_surface(mesh, 20000, seed=seed)
    # glTF is y up: the root node turned (x, y, z) into (x, z, -y)
    samples = np.stack([samples[:, 0], -samples[:, 2], samples[:, 1]], axis=1)
    a = cKDTree(cloud).query(samples)[0].mean()
    b = cKDTree(samples).query(cloud)[0].mean()
    return a + b


def test_fit_brings_the_model_closer_to_the_cloud(bundle, workspace, tmp_path):
    # the tiny bundle's random weights decode one cuboid for a whole bridge; fitting it to the cropped
    # cloud must bring the written model closer to that cloud (trimesh + scipy)
    from plyfile import PlyData
    box = str(workspace / "labels" / "obb.json")
    gt = json.loads((workspace / "labels" / "obb.json").read_text())
    v = PlyData.read(str(workspace / "dense" / "fused.ply"))["vertex"]
    pts = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(float)
    cloud = br.obb_crop(pts, [gt[k] for k in ("tx", "ty", "rz", "dx", "dy", "tz", "dz")])
    raw = br.reconstruct(str(workspace), str(tmp_path / "raw"), model=str(bundle), obb=box, fit=False)
    fit = br.reconstruct(str(workspace), str(tmp_path / "fit"), model=str(bundle), obb=box, search=False,
                         fill=False)
    assert raw["fit"] is None and raw["fill"] is None
    f = fit["fit"]
    assert f["cost_after"] < f["cost_before"] and f["accepted"] > 0, f
    assert fit["counts"]["components"] == f["components_after"]
    before = _chamfer_to_cloud(tmp_path / "raw" / "model.glb", cloud)
    after = _chamfer_to_cloud(tmp_path / "fit" / "model.glb", cloud)
    assert after < 0.95 * before, (before, after)
    # asked for, the second fit (sections grown at most 4 times) starts from the same decoded tree; the
    # one closer to the cloud is the model, and without it there is one fit
    assert fit["second_fit"] is None and raw["second_fit"] is None
    two = br.reconstruct(str(workspace), str(tmp_path / "two"), model=str(bundle), obb=box, search=False,
                         fill=False, second_fit=True)
    sf = two["second_fit"]
    assert sf["kept"] == ("second" if sf["plain_second"] < sf["plain_first"] else "first"), sf
    assert two["fit"]["cost_before"] == f["cost_before"]
    if sf["kept"] == "first":
        assert (tmp_path / "two" / "tree.json").read_bytes() == (tmp_path / "fit" / "tree.json").read_bytes()
    # the structure is the decoder's: same node count, same depth
    assert fit["counts"]["tree_nodes"] == raw["counts"]["tree_nodes"]
    assert br.tree_stats((tmp_path / "fit" / "tree.json").read_text())["nodes"] == \
        br.tree_stats((tmp_path / "raw" / "tree.json").read_text())["nodes"]


def test_search_keeps_only_what_the_cloud_prefers(bundle, workspace, tmp_path):
    box = str(workspace / "labels" / "obb.json")
    # (the cuboids for unexplained points are off in both: they come after the search)
    off = br.reconstruct(str(workspace), str(tmp_path / "off"), model=str(bundle), obb=box, search=False,
                         fill=False)
    on = br.reconstruct(str(workspace), str(tmp_path / "on"), model=str(bundle), obb=box, fill=False)
    assert off["search"] is None
    s = on["search"]
    # it starts from the fitted tree; every change it keeps lowers the plain distance D
    assert s["cost_before"] == on["fit"]["cost_after"] == off["fit"]["cost_after"]
    assert s["plain_after"] <= s["plain_before"]
    assert len(s["tries"]) <= 16 and s["components_after"] == on["counts"]["components"]
    for t in s["tries"]:
        assert t["from"] != t["to"] and t["prob"] >= 0.2 and t["path"].startswith("/"), t
    same = (tmp_path / "on" / "tree.json").read_bytes() == (tmp_path / "off" / "tree.json").read_bytes()
    if any(t["accepted"] for t in s["tries"]) or s["pruned"]:
        assert s["plain_after"] < s["plain_before"] and not same
    else:
        assert s["plain_after"] == s["plain_before"] and same
    # a workspace without a fit has no search either
    raw = br.reconstruct(str(workspace), str(tmp_path / "raw"), model=str(bundle), obb=box, fit=False)
    assert raw["search"] is None


def test_ground_mask_marks_the_terrain_not_the_bridge(workspace):
    # scipy's distances to the ground-truth surface are the reference: the points the
    # mask takes are far from the bridge, the ones it leaves are on it
    from plyfile import PlyData
    from scipy.spatial import cKDTree

    def load(p):
        v = PlyData.read(str(p))["vertex"]
        return np.stack([v["x"], v["y"], v["z"]], axis=1).astype(float)

    gt = json.loads((workspace / "labels" / "obb.json").read_text())
    box = [gt[k] for k in ("tx", "ty", "rz", "dx", "dy", "tz", "dz")]
    crop = br.obb_crop(load(workspace / "dense" / "fused.ply"), box)
    m = np.asarray(br.ground_mask(crop, box))
    assert m.dtype == bool and m.shape == (len(crop),)
    far = cKDTree(load(workspace / "labels" / "gt_points.ply")).query(crop)[0] > 0.02 * gt["dz"]
    assert far.mean() > 0.05, far.mean()  # the box holds terrain
    assert m[far].mean() > 0.8, m[far].mean()
    assert m[~far].mean() < 0.05, m[~far].mean()
    # options in box heights: no band, no ground
    assert not np.asarray(br.ground_mask(crop, box, band=0.0)).any()


def test_refine_box_turns_a_yawed_box_onto_the_bridge(workspace):
    # synth's labels/obb.json is the reference: a box 0.03 rad off comes back to
    # within a few thousandths of its yaw, from either side
    from plyfile import PlyData

    v = PlyData.read(str(workspace / "dense" / "fused.ply"))["vertex"]
    pts = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(float)
    gt = json.loads((workspace / "labels" / "obb.json").read_text())
    box = [gt[k] for k in ("tx", "ty", "rz", "dx", "dy", "tz", "dz")]
    for turn in (0.03, -0.03):
        off = list(box)
        off[2] += turn
        r = br.refine_box(pts, off)
        assert r is not None
        err = (r["obb"][2] - box[2] + np.pi / 2) % np.pi - np.pi / 2
        assert abs(err) < 0.006, (turn, err)
        assert r["yaw_change"] == pytest.approx(r["obb"][2] - off[2], abs=1e-12)
        assert r["obb"][4] == pytest.approx(r["width_after"], abs=1e-9)
        assert [r["obb"][k] for k in (3, 5, 6)] == [off[k] for k in (3, 5, 6)]
        # the same call gives the same box
        assert br.refine_box(pts, off) == r
    # a range of 0 keeps the yaw; unusable options or too few points give None
    assert br.refine_box(pts, box, range=0.0)["yaw_change"] == 0.0
    assert br.refine_box(pts, box, step=0.0) is None
    assert br.refine_box(pts, box, width_density=1.5) is None
    # the width from the quantiles instead: within 15 % of the true width either way
    for wd in (0.05, 0.0):
        assert abs(br.refine_box(pts, box, width_density=wd)["obb"][4] / box[4] - 1) < 0.15, wd
    assert br.refine_box(pts[:5], box) is None


def test_refine_length_grows_a_short_box_to_the_deck_ends(workspace):
    # synth's labels/obb.json is the reference: a box 16 % short (8 % at each end,
    # or all of it at one end) grows back to within 3 % of the true length and centre
    from plyfile import PlyData

    v = PlyData.read(str(workspace / "dense" / "fused.ply"))["vertex"]
    pts = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(float)
    gt = json.loads((workspace / "labels" / "obb.json").read_text())
    box = [gt[k] for k in ("tx", "ty", "rz", "dx", "dy", "tz", "dz")]
    axis = np.array([np.cos(box[2]), np.sin(box[2])])
    for along in (0.0, 0.08):
        short = list(box)
        short[3] = 0.84 * box[3]
        short[0] += axis[0] * along * box[3]
        short[1] += axis[1] * along * box[3]
        r = br.refine_length(pts, short)
        assert r is not None
        got = r["obb"]
        assert abs(got[3] / box[3] - 1.0) < 0.03, (along, got[3], box[3])
        centre = np.dot(np.array(got[:2]) - np.array(box[:2]), axis)
        assert abs(centre) < 0.03 * box[3], (along, centre)
        assert [got[k] for k in (2, 4, 5, 6)] == [short[k] for k in (2, 4, 5, 6)]
        assert got[3] == pytest.approx(short[3] + sum(r["grown"]), abs=1e-9)
        assert br.refine_length(pts, short) == r
    # the true box barely grows; no growth allowed keeps it; bad options give None
    assert sum(br.refine_length(pts, box)["grown"]) < 0.03 * box[3]
    assert br.refine_length(pts, box, max_grow=0.0)["grown"] == [0.0, 0.0]
    assert br.refine_length(pts, box, band=0.0) is None


def test_refine_top_finds_the_towers_top_that_the_height_quantile_cuts(workspace, bundle, tmp_path):
    # synth's labels/obb.json (the members' bounding box) is the reference: the box
    # tightened to the 0.5 % / 99.5 % height quantiles of its points ends below the
    # towers' top; the highest column of points puts it back within 2 % of the height
    from plyfile import PlyData

    v = PlyData.read(str(workspace / "dense" / "fused.ply"))["vertex"]
    pts = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(float)
    gt = json.loads((workspace / "labels" / "obb.json").read_text())
    box = [gt[k] for k in ("tx", "ty", "rz", "dx", "dy", "tz", "dz")]
    top = box[5] + 0.5 * box[6]
    for cut in (0.1, 0.2):
        low = list(box)
        low[6] = (1.0 - cut) * box[6]
        low[5] = box[5] - 0.5 * cut * box[6]
        r = br.refine_top(pts, low)
        assert r is not None and r["top_before"] == pytest.approx(top - cut * box[6])
        assert abs(r["top_after"] - top) < 0.02 * box[6], (cut, r["top_after"], top)
        got = r["obb"]
        assert got[5] - 0.5 * got[6] == pytest.approx(low[5] - 0.5 * low[6], abs=1e-9)
        assert got[:5] == low[:5]
        assert br.refine_top(pts, low) == r
    # the true box's top stays within 2 %; no reach above a low box keeps it low;
    # bad options give None
    assert abs(br.refine_top(pts, box)["top_after"] - top) < 0.02 * box[6]
    low = list(box)
    low[6], low[5] = 0.5 * box[6], box[5] - 0.25 * box[6]
    assert br.refine_top(pts, low, reach=0.0)["top_after"] <= low[5] + 0.5 * low[6] + 1e-9
    assert br.refine_top(pts, box, k=0) is None
    assert br.refine_top(pts[:0], box) is None
    # in reconstruct (by default) the box's top is the column top of the box it follows
    one = br.reconstruct(str(workspace), str(tmp_path / "one"), model=str(bundle), obb="classical",
                         compare_boxes=False, fit=False, refine_top=False)
    up = br.reconstruct(str(workspace), str(tmp_path / "up"), model=str(bundle), obb="classical",
                        compare_boxes=False, fit=False)
    t = up["obb_top"]
    b0, b1 = one["obb"], up["obb"]
    if t is None:
        assert b1 == b0
    else:
        assert t["top_before"] == pytest.approx(b0[5] + 0.5 * b0[6], abs=1e-9)
        assert b1[5] + 0.5 * b1[6] == pytest.approx(t["top_after"], abs=1e-9)
        assert b1[5] - 0.5 * b1[6] == pytest.approx(b0[5] - 0.5 * b0[6], abs=1e-9)
        assert b1[:5] == b0[:5]


def test_refine_axis_turns_a_box_across_the_bridge_back_onto_it(workspace, bundle, tmp_path):
    # synth's labels/obb.json is the reference: the true box turned by 90° about its
    # centre (a box network's short-wide-bridge mistake) is given a quarter turn back
    # onto the bridge's length by the long axis of the points above the ground, its
    # extents and heights kept; the true box itself is left alone
    from plyfile import PlyData

    v = PlyData.read(str(workspace / "dense" / "fused.ply"))["vertex"]
    pts = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(float)
    gt = json.loads((workspace / "labels" / "obb.json").read_text())
    box = [gt[k] for k in ("tx", "ty", "rz", "dx", "dy", "tz", "dz")]
    assert br.refine_axis(pts, box) is None
    across = list(box)
    across[2] = box[2] + 0.5 * np.pi + 0.03
    r = br.refine_axis(pts, across)
    assert r is not None and r["ratio"] >= 1.5 and r["points"] > 16
    # a quarter turn, the estimate's 0.03 rad left for the yaw refinement
    assert abs(r["yaw_change"]) == pytest.approx(0.5 * np.pi)
    off = (r["obb"][2] - box[2] + 0.5 * np.pi) % np.pi - 0.5 * np.pi
    assert off == pytest.approx(0.03, abs=1e-9), off
    assert [r["obb"][i] for i in (0, 1, 3, 4, 5, 6)] == [across[i] for i in (0, 1, 3, 4, 5, 6)]
    assert br.refine_axis(pts, r["obb"]) is None
    # a bar no cloud clears, and no points: not turned
    assert br.refine_axis(pts, across, min_ratio=1e9) is None
    assert br.refine_axis(pts[:0], across) is None
    # reconstruct reports it (the classical box lies along the bridge: not turned)
    rep = br.reconstruct(str(workspace), str(tmp_path / "a"), model=str(bundle), obb="classical",
                         compare_boxes=False, fit=False)
    unturned = br.reconstruct(str(workspace), str(tmp_path / "b"), model=str(bundle),
                              obb="classical", compare_boxes=False, fit=False, refine_axis=False)
    assert "obb_axis" in rep and rep["obb_axis"] is None and unturned["obb_axis"] is None
    assert rep["obb"] == unturned["obb"]


def test_irregular_shapes_are_small_meshes(tmp_path):
    # the shipped model decodes a tower on this bridge; trimesh reads the model back
    trimesh = pytest.importorskip("trimesh")
    ws = tmp_path / "ws"
    br.synth_write_sample(str(ws), 6, preset="test", image_size=(96, 72), views=6,
                          dense_samples=20000, sparse_points=1500, tower_resolution=16)
    model = ROOT / "models" / "default"
    box = str(ws / "labels" / "obb.json")
    runs = {}
    for faces in (128, 40, 0):
        out = tmp_path / f"f{faces}"
        rep = br.reconstruct(str(ws), str(out), model=str(model), obb=box, search=False,
                             fit_evaluations=200, irregular_faces=faces)
        tree = (out / "tree.json").read_text()
        runs[faces] = (rep, br.tree_stats(tree), json.loads(tree), trimesh.load(out / "model.glb"))
    rep, st = runs[128][:2]
    assert st["irregulars"] >= 1 and rep["counts"]["meshed_irregulars"] == st["irregulars"]
    assert runs[0][0]["counts"]["meshed_irregulars"] == 0
    # the structure is the same; only the irregular shapes' share of the data size changes
    assert st["components"] == runs[0][1]["components"]
    grid = st["component_irregulars"] * (6 + 16**3)
    assert runs[0][1]["data_size"] - st["data_size"] > 0.7 * grid

    def meshes(node):
        if node[0] == "shape":
            return [node[1]["mesh"]] if node[1]["type"] == "irregular" else []
        return [m for c in node[1:] if isinstance(c, list) for m in meshes(c)]

    for faces in (128, 40):
        ms = meshes(runs[faces][2]["root"])
        assert ms and all(0 < len(m["faces"]) <= faces for m in ms)
    assert runs[40][1]["data_size"] < st["data_size"]
    # the model trimesh reads has the tree's triangles: fewer with meshes than grids
    tris = {f: sum(len(g.faces) for g in r[3].geometry.values()) for f, r in runs.items()}
    assert tris[40] < tris[128] < tris[0]


def test_reconstruct_leaves_the_ground_out_of_the_fit(bundle, workspace, tmp_path):
    box = str(workspace / "labels" / "obb.json")
    on = br.reconstruct(str(workspace), str(tmp_path / "on"), model=str(bundle), obb=box, search=False)
    off = br.reconstruct(str(workspace), str(tmp_path / "off"), model=str(bundle), obb=box, search=False,
                         ground=False)
    assert off["counts"]["ground_points"] == 0
    assert on["counts"]["ground_points"] > 0.05 * on["counts"]["cropped_points"]
    assert on["fit"]["cloud_points"] < off["fit"]["cloud_points"]


def test_reconstruct_failures_write_nothing(bundle, workspace, tmp_path):
    out = tmp_path / "out"
    with pytest.raises(br.InvalidInputError, match="no model bundle: pass --model DIR"):
        br.reconstruct(str(workspace), str(out))
    with pytest.raises(br.InvalidInputError, match="obb must be"):
        br.reconstruct(str(workspace), str(out), model=str(bundle), obb="magic")
    ws = tmp_path / "ws"
    shutil.copytree(workspace, ws)
    first = min((ws / "images").iterdir())
    first.write_bytes(b"\x89PNG\r\n\x1a\nbroken")
    with pytest.raises(br.FormatError, match=str(first.name)):
        br.reconstruct(str(ws), str(out), model=str(bundle), views=6)
    shutil.rmtree(ws / "images")
    with pytest.raises(br.InvalidInputError, match="no images"):
        br.reconstruct(str(ws), str(out), model=str(bundle))
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".bridgerecon-partial-")]
