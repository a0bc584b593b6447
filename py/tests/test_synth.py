"""synth cross-checks against references nobody here wrote: pycolmap, plyfile, json."""

import json

import bridgerecon_rs as br
import numpy as np
import pycolmap
import pytest
from plyfile import PlyData

TINY = {"image_size": (96, 72), "views": 6, "dense_samples": 20000, "sparse_points": 1500, "tower_resolution": 12}


# seed 21 draws an OPENCV camera, seed 20 a SIMPLE_RADIAL one (checked below)
@pytest.fixture(scope="module", params=[("text", 21, "OPENCV"), ("binary", 20, "SIMPLE_RADIAL"), ("text", 20, "SIMPLE_RADIAL")])
def workspace(tmp_path_factory, request):
    fmt, seed, model = request.param
    out = tmp_path_factory.mktemp(f"ws_{fmt}_{seed}")
    info = br.synth_write_sample(str(out), seed, sparse_format=fmt, **TINY)
    info["model"] = model
    return out, info


def test_pycolmap_opens_and_reprojects_within_a_hundredth_of_a_pixel(workspace):
    out, info = workspace
    rec = pycolmap.Reconstruction(str(out / "sparse" / "0"))
    assert rec.num_images() == info["images"] == 6
    assert [c.model.name for c in rec.cameras.values()] == [info["model"]]
    assert rec.num_points3D() == info["points3d"] > 100
    worst = 0.0
    n_obs = 0
    for pid, p in rec.points3D.items():
        assert p.track.length() >= 2
        for el in p.track.elements:
            img = rec.images[el.image_id]
            cam = rec.cameras[img.camera_id]
            pc = img.cam_from_world() * p.xyz
            assert pc[2] > 0
            px = cam.img_from_cam(pc)
            ob = img.points2D[el.point2D_idx]
            assert ob.point3D_id == pid
            worst = max(worst, float(np.linalg.norm(np.asarray(px)[:2] - np.asarray(ob.xy))))
            n_obs += 1
    assert n_obs > 2 * info["points3d"] - 1
    assert worst < 0.01, worst


def test_workspace_files_are_readable_by_reference_readers(workspace):
    out, info = workspace
    dense = PlyData.read(str(out / "dense" / "fused.ply"))["vertex"]
    assert dense.count == info["dense_points"]
    assert {"x", "y", "z"} <= set(dense.data.dtype.names)
    mesh = PlyData.read(str(out / "labels" / "gt_mesh.ply"))
    assert mesh["face"].count > 100
    obb = json.loads((out / "labels" / "obb.json").read_text())
    assert set(obb) == {"tx", "ty", "rz", "dx", "dy", "tz", "dz"} and obb["dz"] > 0
    comps = json.loads((out / "labels" / "components.json").read_text())
    assert len(comps) == info["components"]
    fams = {c["family"] for c in comps}
    family = json.loads((out / "labels" / "params.json").read_text())["params"]["family"]
    expected = {"tower", "abutment"}
    expected |= {"top_chord", "bottom_chord", "floor_beam"} if family.endswith("truss") else {"box_girder"}
    expected |= {"main_cable", "hanger", "anchorage"} if family.startswith("suspension") else {"cable"}
    assert expected <= fams, (family, fams)
    tree = json.loads((out / "labels" / "tree.json").read_text())
    assert tree["format"] == "bridgerecon-tree" and "root" in tree
    # the gt mesh lies inside the OBB (world -> local)
    x = np.stack([mesh["vertex"][k] for k in "xyz"], axis=1)
    c, s = np.cos(obb["rz"]), np.sin(obb["rz"])
    d = x - [obb["tx"], obb["ty"], obb["tz"]]
    local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)
    half = np.array([obb["dx"], obb["dy"], obb["dz"]]) / 2
    assert np.all(np.abs(local) <= half + 1e-6)


def test_training_sample_shapes_and_masks():
    t = br.synth_training_sample(3, size=48, dense_samples=8000, tower_resolution=8)
    n, v = t["points"].shape[0], t["grey"].shape[0]
    assert 4000 <= n <= 8000 and t["points"].dtype == np.float32 and t["points"].shape == (n, 3)
    assert 4 <= v <= 8 and t["grey"].shape == t["mask"].shape == (v, 48, 48)
    assert t["grey"].dtype == np.uint8 and set(np.unique(t["mask"])) <= {0, 255}
    assert int(t["height"]) == 72 and int(t["width"]) > 72
    # normalised frame: the OBB height is 1, points inside the (slightly enlarged) box
    assert np.abs(t["points"][:, 2]).max() <= 0.52
    # every point that projects into a view lands in its mask (pycolmap's projection)
    cam = pycolmap.Camera.create_from_model_name(1, t["camera_model"], 1.0, int(t["width"]), int(t["height"]))
    cam.params = t["camera_params"]
    obb = t["obb"]
    c, s = np.cos(obb[2]), np.sin(obb[2])
    p = t["points"].astype(np.float64) * obb[6]
    world = np.stack([c * p[:, 0] - s * p[:, 1] + obb[0], s * p[:, 0] + c * p[:, 1] + obb[1], p[:, 2] + obb[5]], 1)
    for k in range(v):
        q = t["qvec"][k]
        rot = pycolmap.Rotation3d(np.array([q[1], q[2], q[3], q[0]]))
        pose = pycolmap.Rigid3d(rot, t["tvec"][k])
        pc = (pose.matrix()[:, :3] @ world.T).T + pose.matrix()[:, 3]
        front = pc[:, 2] > 0
        px = np.asarray(cam.img_from_cam(pc[front]))[:, :2]
        w, h = int(t["width"]), int(t["height"])
        ok = (px[:, 0] >= 0) & (px[:, 1] >= 0) & (px[:, 0] < w) & (px[:, 1] < h)
        # the photograph (4:3, 3:2 or 16:9, height 72) is squeezed to 48 x 48
        ij = np.floor(px[ok] * [48 / w, 48 / h]).astype(int)
        assert ok.sum() > 0
        assert np.all(t["mask"][k][ij[:, 1], ij[:, 0]] == 255)
    again = br.synth_training_sample(3, size=48, dense_samples=8000, tower_resolution=8)
    assert np.array_equal(again["points"], t["points"]) and np.array_equal(again["grey"], t["grey"])


def test_bad_options_raise_the_project_errors(tmp_path):
    with pytest.raises(br.InvalidInputError):
        br.synth_write_sample(str(tmp_path), 1, preset="nope", **TINY)
    with pytest.raises(br.InvalidInputError):
        br.synth_training_sample(1, views=(1, 1))


def _read_shard(path):
    """A reference reader of the shard format (plain numpy)."""
    data = path.read_bytes()
    assert data[:8] == b"BRSHARD1"
    h = int.from_bytes(data[8:16], "little")
    header = json.loads(data[16 : 16 + h])
    payload = memoryview(data)[16 + h :]
    out = []
    for s in header["samples"]:
        arrays = {}
        for k in ("points", "grey", "mask", "qvec", "tvec"):
            m = s[k]
            n = int(np.prod(m["shape"]))
            arrays[k] = np.frombuffer(payload, dtype=m["dtype"], count=n, offset=m["offset"]).reshape(m["shape"])
        out.append((s, arrays))
    return out


def test_shards_match_the_in_memory_training_form(tmp_path):
    opts = {"size": 48, "dense_samples": 8000, "tower_resolution": 8}
    assert br.synth_generate_shards(str(tmp_path), 3, 9, per_shard=2, **opts) == 2
    shards = sorted(tmp_path.glob("shard_*.brs"))
    assert [p.name for p in shards] == ["shard_000000.brs", "shard_000001.brs"]
    samples = _read_shard(shards[0]) + _read_shard(shards[1])
    assert len(samples) == 3
    meta, arr = samples[2]
    ref = br.synth_training_sample(meta["seed"], **opts)
    for k in ("points", "grey", "mask", "qvec", "tvec"):
        assert np.array_equal(arr[k], ref[k]), k
    assert meta["tree"] == json.loads(ref["tree_json"])
    assert br.synth_generate_shards(str(tmp_path), 3, 9, per_shard=2, **opts) == 0
