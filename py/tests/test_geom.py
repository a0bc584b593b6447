"""geom cross-checks against references nobody here wrote: scipy, pycolmap, plyfile, laspy."""

import bridgerecon_rs as br
import numpy as np
import pytest
from scipy.spatial import cKDTree


def _ref_chamfer(a, b, taus):
    da, _ = cKDTree(b).query(a, workers=-1)
    db, _ = cKDTree(a).query(b, workers=-1)
    out = {
        "accuracy": da.mean(),
        "completeness": db.mean(),
        "chamfer": da.mean() + db.mean(),
        "chamfer_squared": (da**2).mean() + (db**2).mean(),
        "hausdorff": max(da.max(), db.max()),
    }
    f = []
    for t in taus:
        p, r = (da <= t).mean(), (db <= t).mean()
        f.append(2 * p * r / (p + r) if p + r > 0 else 0.0)
    out["fscores"] = f
    return out


def _clouds(kind, n, m, seed, offset=0.0):
    rng = np.random.default_rng(seed)
    if kind == "uniform":
        a = rng.uniform(0, 100, (n, 3))
        b = rng.uniform(0, 100, (m, 3))
    else:  # bridge-like: points on thin members with noise
        def members(k):
            t = rng.uniform(0, 1, k)
            which = rng.integers(0, 40, k)
            x0 = which * 12.0
            p = np.stack([x0 + t * 12.0, (which % 2) * 15.0 + rng.normal(0, 0.05, k),
                          (which % 3) * 4.0 + rng.normal(0, 0.05, k)], axis=1)
            return p
        a, b = members(n), members(m)
    return a + offset, b + offset


@pytest.mark.parametrize("kind", ["uniform", "surface"])
@pytest.mark.parametrize("offset", [0.0, 4.5e6])
def test_chamfer_f64_matches_scipy(kind, offset):
    a, b = _clouds(kind, 20_000, 15_000, 1, offset)
    taus = [0.05, 0.5, 2.0]
    ref = _ref_chamfer(a, b, taus)
    got = br.chamfer(a, b, thresholds=taus, precision="f64")
    for k in ["accuracy", "completeness", "chamfer", "chamfer_squared", "hausdorff"]:
        assert got[k] == pytest.approx(ref[k], rel=1e-9), k
    assert [f["fscore"] for f in got["fscores"]] == pytest.approx(ref["fscores"], rel=1e-12)


@pytest.mark.parametrize("kind", ["uniform", "surface"])
def test_chamfer_f32_within_documented_tolerance(kind):
    # f32 trees choose the neighbour; distances are re-measured in f64. Documented:
    # each distance within ~6e-8 x extent of the exact one.
    a, b = _clouds(kind, 20_000, 15_000, 2, 4.5e6)
    ref = _ref_chamfer(a, b, [0.5])
    got = br.chamfer(a, b, thresholds=[0.5], precision="f32")
    extent = np.ptp(np.vstack([a, b]), axis=0).max()
    assert abs(got["chamfer"] - ref["chamfer"]) <= 2 * 6e-8 * extent
    assert got["hausdorff"] == pytest.approx(ref["hausdorff"], abs=6e-8 * extent)


def test_chamfer_accepts_float32_and_rejects_bad_shapes():
    a = np.random.default_rng(0).random((100, 3)).astype(np.float32)
    r = br.chamfer(a, a)
    assert r["chamfer"] == 0.0
    with pytest.raises(br.InvalidInputError, match=r"shape \(N, 3\)"):
        br.chamfer(np.zeros((4, 2)), a)
    with pytest.raises(br.InvalidInputError, match="no points"):
        br.chamfer(np.zeros((0, 3)), a)
    with pytest.raises(br.BridgeReconError, match="non-finite"):
        br.chamfer(np.array([[np.nan, 0, 0]]), a)


# --- cameras against pycolmap ---------------------------------------------------

CAMERAS = {
    "SIMPLE_PINHOLE": [800.0, 320.0, 240.0],
    "PINHOLE": [800.0, 790.0, 320.0, 240.0],
    "SIMPLE_RADIAL": [800.0, 320.0, 240.0, -0.08],
    "RADIAL": [800.0, 320.0, 240.0, -0.08, 0.02],
    "OPENCV": [800.0, 790.0, 320.0, 240.0, -0.08, 0.02, 0.001, -0.0015],
    "OPENCV_FISHEYE": [800.0, 790.0, 320.0, 240.0, 0.05, -0.01, 0.002, -0.001],
    "FULL_OPENCV": [800.0, 790.0, 320.0, 240.0, -0.08, 0.02, 0.001, -0.0015, 0.003, 0.01, -0.002, 0.001],
}


@pytest.mark.parametrize("model", sorted(CAMERAS))
def test_projection_matches_pycolmap(model):
    pycolmap = pytest.importorskip("pycolmap")
    params = CAMERAS[model]
    cam = pycolmap.Camera(model=model, width=640, height=480, params=params)
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(-0.4, 0.4, 500), rng.uniform(-0.3, 0.3, 500), np.ones(500)])
    pts *= rng.uniform(1, 50, (500, 1))
    ours = br.project(model, 640, 480, params, pts)
    ref = np.asarray(cam.img_from_cam(pts))
    assert np.abs(ours - ref).max() < 1e-6
    back = br.unproject(model, 640, 480, params, ref)
    ref_back = np.asarray(cam.cam_from_img(ref))
    assert np.abs(back - ref_back[:, :2]).max() < 1e-9


# --- COLMAP models against pycolmap -----------------------------------------------

def _pycolmap_model(pycolmap, tmp_path):
    r = pycolmap.Reconstruction()
    rng = np.random.default_rng(9)
    for cid, (model, params) in enumerate(sorted(CAMERAS.items()), start=1):
        r.add_camera_with_trivial_rig(
            pycolmap.Camera(model=model, width=640, height=480, params=params, camera_id=cid))
    pts3d = rng.uniform(-5, 5, (50, 3)) + [0, 0, 30]
    for iid in range(1, 8):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        pose = pycolmap.Rigid3d(pycolmap.Rotation3d(q[[1, 2, 3, 0]]), rng.normal(size=3))
        xy = rng.uniform(0, 640, (20, 2))
        img = pycolmap.Image(name=f"img_{iid}.png", camera_id=(iid % 7) + 1, image_id=iid,
                             points2D=[pycolmap.Point2D(p) for p in xy])
        r.add_image_with_trivial_frame(img, pose)
    for k, p in enumerate(pts3d):
        tr = pycolmap.Track()
        tr.add_element(k % 7 + 1, k % 20)
        r.add_point3D(p, tr, rng.integers(0, 255, 3).astype(np.uint8))
    return r


@pytest.mark.parametrize("fmt", ["text", "binary"])
def test_colmap_reads_what_pycolmap_writes_and_back(fmt, tmp_path):
    pycolmap = pytest.importorskip("pycolmap")
    r = _pycolmap_model(pycolmap, tmp_path)
    d = tmp_path / "sparse" / "0"
    d.mkdir(parents=True)
    (r.write_text if fmt == "text" else r.write_binary)(str(d))
    ws = br.open_workspace(tmp_path)
    assert ws["sparse_format"] == fmt
    assert any("rigs" in f for f in ws["found"])
    m = ws["model"]
    assert len(m["cameras"]) == r.num_cameras() and len(m["images"]) == r.num_images()
    for c in m["cameras"]:
        ref = r.cameras[c["id"]]
        assert c["model"] == ref.model.name and c["params"] == list(ref.params)
    for im in m["images"]:
        ref = r.images[im["id"]]
        assert im["name"] == ref.name
        q = ref.cam_from_world().rotation.quat  # x y z w
        assert np.allclose(im["qvec"], [q[3], q[0], q[1], q[2]], atol=0) or np.allclose(
            im["qvec"], [-q[3], -q[0], -q[1], -q[2]], atol=0)
        assert np.array_equal(im["tvec"], ref.cam_from_world().translation)
        assert np.array_equal(im["xys"], np.array([p.xy for p in ref.points2D]))
    ids = m["points3D"]["ids"]
    for i, pid in enumerate(ids):
        assert np.array_equal(m["points3D"]["xyz"][i], r.points3D[int(pid)].xyz)


def test_pycolmap_reads_what_we_write(tmp_path):
    pycolmap = pytest.importorskip("pycolmap")
    r = _pycolmap_model(pycolmap, tmp_path)
    src = tmp_path / "src"
    src.mkdir()
    r.write_binary(str(src))
    # Round trip through bridgerecon's own writer (text and binary) via the CLI-free
    # path: read with ours, write with ours, read with pycolmap.
    import bridgerecon
    for fmt in ["text", "binary"]:
        out = tmp_path / f"ours_{fmt}"
        bridgerecon.convert_colmap(src, out, fmt)
        back = pycolmap.Reconstruction()
        back.read(str(out))
        assert back.num_images() == r.num_images() and back.num_points3D() == r.num_points3D()
        for iid, im in r.images.items():
            b = back.images[iid]
            assert b.name == im.name
            assert np.allclose(b.cam_from_world().matrix(), im.cam_from_world().matrix(), atol=1e-15)
        for cid, c in r.cameras.items():
            assert list(back.cameras[cid].params) == list(c.params)


# --- PLY against plyfile, LAS against laspy ---------------------------------------

@pytest.mark.parametrize("text", [True, False])
@pytest.mark.parametrize("byte_order", ["<", ">"])
def test_ply_reads_plyfile_output(tmp_path, text, byte_order):
    plyfile = pytest.importorskip("plyfile")
    rng = np.random.default_rng(3)
    n = 1000
    v = np.zeros(n, dtype=[("x", "f8"), ("y", "f8"), ("z", "f8"), ("intensity", "f4"),
                           ("red", "u1"), ("green", "u1"), ("blue", "u1"), ("nx", "f4"), ("ny", "f4"), ("nz", "f4")])
    for k in ["x", "y", "z"]:
        v[k] = rng.uniform(-1e3, 1e3, n)
    for k in ["red", "green", "blue"]:
        v[k] = rng.integers(0, 256, n)
    for k in ["nx", "ny", "nz", "intensity"]:
        v[k] = rng.normal(size=n)
    faces = np.zeros(5, dtype=[("vertex_indices", "i4", (3,))])
    faces["vertex_indices"] = rng.integers(0, n, (5, 3))
    el = [plyfile.PlyElement.describe(v, "vertex"), plyfile.PlyElement.describe(faces, "face")]
    p = tmp_path / "a.ply"
    plyfile.PlyData(el, text=text, byte_order=byte_order).write(str(p))
    got = br.read_points(p)
    assert np.array_equal(got["positions"], np.column_stack([v["x"], v["y"], v["z"]]))
    assert np.array_equal(got["colors"], np.column_stack([v["red"], v["green"], v["blue"]]))
    assert np.array_equal(got["normals"], np.column_stack([v["nx"], v["ny"], v["nz"]]))
    _verts, f = br.read_mesh(p)
    assert np.array_equal(f, faces["vertex_indices"])


@pytest.mark.parametrize("ascii", [True, False])
def test_plyfile_reads_what_we_write(tmp_path, ascii):
    plyfile = pytest.importorskip("plyfile")
    rng = np.random.default_rng(4)
    pts = rng.uniform(-1e6, 1e6, (500, 3))
    faces = rng.integers(0, 500, (30, 3))
    p = tmp_path / "b.ply"
    br.write_ply(p, pts, faces, ascii=ascii, double=True)
    d = plyfile.PlyData.read(str(p))
    got = np.column_stack([d["vertex"][k] for k in "xyz"])
    assert np.array_equal(got, pts)
    assert np.array_equal(np.vstack(d["face"]["vertex_indices"]), faces)


@pytest.mark.parametrize("ext", ["las", "laz"])
def test_las_matches_laspy(tmp_path, ext):
    laspy = pytest.importorskip("laspy")
    rng = np.random.default_rng(6)
    hdr = laspy.LasHeader(point_format=3, version="1.2")
    hdr.scales = [0.001, 0.001, 0.001]
    hdr.offsets = [500000.0, 4000000.0, 0.0]
    las = laspy.LasData(hdr)
    n = 2000
    las.x = 500000 + rng.uniform(0, 100, n)
    las.y = 4000000 + rng.uniform(0, 100, n)
    las.z = rng.uniform(0, 50, n)
    las.red = rng.integers(0, 65536, n)
    las.green = rng.integers(0, 65536, n)
    las.blue = rng.integers(0, 65536, n)
    p = tmp_path / f"c.{ext}"
    las.write(str(p))
    ref = laspy.read(str(p))
    got = br.read_points(p)
    assert np.array_equal(got["positions"], np.column_stack([ref.x, ref.y, ref.z]))
    assert np.array_equal(got["colors"], np.column_stack([ref.red, ref.green, ref.blue]) >> 8)


BROKEN = [
    (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n", "truncated or wrong count"),
    (b"PLY?", "not a PLY file"),
    (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\nnan 0 0\n", "non-finite"),
]


@pytest.mark.parametrize("data,msg", BROKEN)
def test_broken_ply_gives_format_error_naming_the_file(tmp_path, data, msg):
    p = tmp_path / "broken.ply"
    p.write_bytes(data)
    with pytest.raises(br.FormatError, match=msg) as e:
        br.read_points(p)
    assert "broken.ply" in str(e.value)


def test_missing_file_is_file_error(tmp_path):
    with pytest.raises(br.FileError, match="nope.ply"):
        br.read_points(tmp_path / "nope.ply")


def test_sampling_is_seeded_and_on_surface():
    import trimesh
    box = trimesh.creation.box(extents=[10, 2, 1])
    v, f = np.asarray(box.vertices, float), np.asarray(box.faces, np.int64)
    s1 = br.sample_surface(v, f, 20_000, 11)
    assert np.array_equal(s1, br.sample_surface(v, f, 20_000, 11))
    # every sample lies on one of the box's faces (|x| = 5, |y| = 1 or |z| = 0.5)
    on_face = np.isclose(np.abs(s1), [5.0, 1.0, 0.5], atol=1e-9).any(axis=1)
    inside = (np.abs(s1) <= np.array([5.0, 1.0, 0.5]) + 1e-9).all(axis=1)
    assert on_face.all() and inside.all()
    # area-weighted: the two 10x2 faces hold 40/64 of the area
    top = (np.abs(np.abs(s1[:, 2]) - 0.5) < 1e-9).mean()
    assert top == pytest.approx(40 / 64, abs=0.01)
