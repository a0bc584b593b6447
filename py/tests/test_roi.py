"""bridgerecon_rs region-of-interest bindings: against numpy / pycolmap references."""

import math
import warnings

import bridgerecon_rs as br
import numpy as np
import pytest

pycolmap = pytest.importorskip("pycolmap")


def box_surface(obb, n, seed, noise=0.0):
    """n points on the surface of obb = [tx, ty, rz, dx, dy, tz, dz] (area-weighted)."""
    tx, ty, rz, dx, dy, tz, dz = obb
    rng = np.random.default_rng(seed)
    d = np.array([dx, dy, dz])
    areas = np.array([dy * dz, dx * dz, dx * dy])
    axis = rng.choice(3, size=n, p=areas / areas.sum())
    local = (rng.random((n, 3)) - 0.5) * d
    sign = np.where(rng.random(n) < 0.5, -0.5, 0.5)
    local[np.arange(n), axis] = sign * d[axis]
    local += rng.normal(0.0, noise, (n, 3)) if noise > 0 else 0.0
    c, s = math.cos(rz), math.sin(rz)
    x = tx + c * local[:, 0] - s * local[:, 1]
    y = ty + s * local[:, 0] + c * local[:, 1]
    return np.stack([x, y, tz + local[:, 2]], axis=1)


def yaw_diff(a, b):
    d = (a - b) % math.pi
    return min(d, math.pi - d)


BOX = [12.0, -7.0, 0.3, 100.0, 10.0, 5.0, 6.0]


def test_sphere_filter_definition():
    pts = np.random.default_rng(0).normal(size=(5000, 3)) * [10.0, 3.0, 1.0] + [5e5, 5e6, 30.0]
    r = br.sphere_filter(pts, k=1.0)
    mu = pts.mean(axis=0)
    sigma = np.sqrt(((pts - mu) ** 2).sum(axis=1).mean())
    np.testing.assert_allclose(r["center"], mu, rtol=0, atol=1e-7)
    assert abs(r["sigma"] - sigma) < 1e-7
    keep = np.linalg.norm(pts - mu, axis=1) < sigma
    np.testing.assert_array_equal(r["keep"], keep)
    np.testing.assert_array_equal(r["points"], pts[keep])
    assert r["radius"] == pytest.approx(sigma)


def test_sphere_filter_errors():
    with pytest.raises(br.InvalidInputError, match="no points left"):
        br.sphere_filter(np.array([[1.0, 2.0, 3.0]]))
    bad = np.zeros((10, 3))
    bad[4, 2] = np.nan
    with pytest.raises(br.InvalidInputError, match="point 4"):
        br.sphere_filter(bad + np.arange(30).reshape(10, 3))
    with pytest.raises(br.InvalidInputError, match=r"shape \(N, 3\)"):
        br.sphere_filter(np.zeros((4, 2)))


def test_bird_view_mapping_and_density():
    pts = box_surface(BOX, 20_000, 1)
    v = br.bird_view(pts, 128, 96, height_channel=True)
    img = v["image"]
    assert img.shape == (2, 96, 128) and img.dtype == np.float32
    assert img.min() >= 0.0 and img.max() == 1.0
    m = v["map"]
    # Brute-force binning with the returned map.
    u = np.floor((pts[:, 0] - m["origin"][0]) / m["pixel_size"]).astype(int)
    w = np.floor((m["origin"][1] - pts[:, 1]) / m["pixel_size"]).astype(int)
    counts = np.zeros((96, 128))
    np.add.at(counts, (w, u), 1)
    np.testing.assert_allclose(img[0], counts / counts.max(), atol=1e-6)
    assert v["points_in_image"] == len(pts)


def test_bird_view_over_sphere_and_front_view():
    pts = box_surface(BOX, 20_000, 2)
    s = br.sphere_filter(pts, k=3.0)
    v = br.bird_view(s["points"], 64, 64, sphere=s)
    assert v["map"]["pixel_size"] == pytest.approx(2 * s["radius"] / 64)
    # Slightly enlarged footprint: surface points on the side faces sit on its border.
    fp = BOX[:3] + [BOX[3] * 1.001, BOX[4] * 1.001]
    f = br.front_view(pts, fp, 100, 20, height_channel=True)
    assert f["image"].shape == (2, 20, 100)
    assert f["points_in_image"] == len(pts)
    with pytest.raises(br.InvalidInputError, match="front view: no points inside the 2D box"):
        br.front_view(pts + [1e4, 0, 0], BOX[:5], 10, 10)


def test_obb_frames_crop_inside():
    rng = np.random.default_rng(3)
    pts = rng.uniform(-80, 80, (20_000, 3)) + [BOX[0], BOX[1], BOX[5]]
    loc = br.obb_to_local(pts, BOX)
    # Reference: rotate by -rz about the centre, scale by 1/dz.
    tx, ty, rz, dx, dy, tz, dz = BOX
    c, s = math.cos(rz), math.sin(rz)
    rel = pts - [tx, ty, tz]
    ref = np.stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1], rel[:, 2]], 1) / dz
    np.testing.assert_allclose(loc, ref, atol=1e-12)
    np.testing.assert_allclose(br.obb_to_world(loc, BOX), pts, atol=1e-9)
    inside = (np.abs(ref[:, 0]) <= dx / 2 / dz) & (np.abs(ref[:, 1]) <= dy / 2 / dz) & (np.abs(ref[:, 2]) <= 0.5)
    np.testing.assert_array_equal(br.obb_inside(pts, BOX), inside)
    np.testing.assert_array_equal(br.obb_crop(pts, BOX), pts[inside])
    with pytest.raises(br.InvalidInputError, match="extent"):
        br.obb_crop(pts, [0, 0, 0, 1, 1, 0, 0])


def test_obb_iou_and_loss():
    a = [0.0, 0.0, 0.0, 2.0, 2.0, 0.0, 2.0]
    b = [1.0, 0.0, 0.0, 2.0, 2.0, 0.0, 2.0]
    assert br.obb_iou(a, a) == pytest.approx(1.0)
    assert br.obb_iou(a, b) == pytest.approx(4.0 / 12.0)
    batch = br.obb_iou(np.array([a, b]), np.array([b, b]))
    np.testing.assert_allclose(batch, [4.0 / 12.0, 1.0])
    gt = np.array([[10.0, 20.0, 0.5, 100.0, 10.0, 5.0, 4.0]])
    pred = gt.copy()
    pred[0, 3] = 110.0
    np.testing.assert_allclose(br.obb_loss(pred, gt), [0.1])
    assert br.obb_loss([1.0, 2.0], [1.0, 4.0]) == pytest.approx(0.5)
    with pytest.raises(br.InvalidInputError, match="undefined"):
        br.obb_loss([1.0, 2.0], [0.0, 4.0])


@pytest.mark.parametrize(
    "obb",
    [
        [12.0, -7.0, 0.3, 100.0, 10.0, 5.0, 6.0],
        [-300.0, 45.0, -1.2, 420.0, 25.0, 40.0, 60.0],
        [512_000.0, 5_100_000.0, 2.5, 30.0, 80.0, 120.0, 15.0],
    ],
)
def test_classical_estimate_recovers_boxes(obb):
    pts = box_surface(obb, 60_000, 4, noise=0.0005 * min(obb[4], obb[6]))
    e = br.estimate_obb_classical(pts)
    tx, ty, rz, dx, dy, _tz, dz = obb
    if dy > dx:
        rz, dx, dy = rz + math.pi / 2, dy, dx
    assert math.degrees(yaw_diff(e[2], rz)) < 1.0
    for got, want in [(e[3], dx), (e[4], dy), (e[6], dz)]:
        assert abs(got - want) < 0.01 * want
    assert np.hypot(e[0] - tx, e[1] - ty) < 0.01 * dy
    assert br.obb_iou(e, obb) > 0.97


def test_classical_estimate_degenerate():
    line = np.stack([np.arange(100.0), 2 * np.arange(100.0), np.arange(100.0) % 7], 1)
    with pytest.raises(br.InvalidInputError, match="collinear"):
        br.estimate_obb_classical(line)
    flat = np.random.default_rng(0).uniform(0, 10, (500, 3))
    flat[:, 2] = 3.0
    with pytest.raises(br.InvalidInputError, match="planar"):
        br.estimate_obb_classical(flat)


def look_at(center, target, up=(0.0, 0.0, 1.0)):
    """COLMAP pose (qvec wxyz, tvec) of a camera at `center` looking at `target`."""
    c = np.asarray(center, float)
    z = np.asarray(target, float) - c
    z /= np.linalg.norm(z)
    x = np.cross(z, -np.asarray(up, float))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    rot = pycolmap.Rotation3d(R)
    qx, qy, qz, qw = rot.quat
    return [qw, qx, qy, qz], list(-R @ c), rot


CAMERAS = [
    ("SIMPLE_PINHOLE", [500.0, 320.0, 240.0]),
    ("PINHOLE", [500.0, 510.0, 320.0, 240.0]),
    ("SIMPLE_RADIAL", [500.0, 320.0, 240.0, -0.05]),
    ("RADIAL", [500.0, 320.0, 240.0, -0.05, 0.01]),
    ("OPENCV", [500.0, 510.0, 320.0, 240.0, -0.05, 0.01, 0.001, -0.002]),
    ("OPENCV_FISHEYE", [500.0, 510.0, 320.0, 240.0, 0.02, -0.01, 0.003, -0.001]),
    ("FULL_OPENCV", [500.0, 510.0, 320.0, 240.0, -0.05, 0.01, 0.001, -0.002, 0.001, 0.002, -0.001, 0.0005]),
]


@pytest.mark.parametrize("model,params", CAMERAS)
def test_projection_agrees_with_pycolmap(model, params):
    pts = box_surface([0.0, 0.0, 0.2, 60.0, 8.0, 10.0, 6.0], 4000, 5)
    q, t, rot = look_at([10.0, -80.0, 25.0], [0.0, 0.0, 10.0])
    view = {"name": "v", "model": model, "width": 640, "height": 480, "params": params, "qvec": q, "tvec": t}
    ours = br.project_points(pts, view)
    cam = pycolmap.Camera(model=model, width=640, height=480, params=params)
    pose = pycolmap.Rigid3d(rot, np.asarray(t))
    pc = pose * pts
    ref = cam.img_from_cam(pc)
    vis = ~np.isnan(ours[:, 0])
    assert vis.sum() > 1000
    np.testing.assert_allclose(ours[vis], ref[vis], atol=1e-7)
    # Everything dropped is outside the image (or behind the camera).
    dropped = ref[~vis]
    inside = (dropped[:, 0] >= 0) & (dropped[:, 0] < 640) & (dropped[:, 1] >= 0) & (dropped[:, 1] < 480)
    assert not inside.any()


def splat_reference(px, w, h):
    """Per-pixel tent-weight twin of the bilinear splat."""
    acc = np.zeros((h, w))
    cx = np.arange(w) + 0.5
    cy = np.arange(h) + 0.5
    for u, v in px:
        wx = np.clip(1 - np.abs(u - cx), 0, None)
        wy = np.clip(1 - np.abs(v - cy), 0, None)
        acc += np.outer(wy, wx)
    return acc


def test_splat_mask_matches_twin_and_conserves_mass():
    obb = [0.0, 0.0, 0.2, 60.0, 8.0, 10.0, 6.0]
    pts = box_surface(obb, 1500, 6)
    q, t, _ = look_at([0.0, 0.0, 400.0], [0.0, 0.0, 0.0], up=(0.0, 1.0, 0.0))
    model, params = CAMERAS[4]
    view = {"name": "nadir", "model": model, "width": 640, "height": 480, "params": params, "qvec": q, "tvec": t}
    w, h = 80, 60
    mask = br.splat_mask(pts, view, w, h)
    assert mask.shape == (h, w) and mask.dtype == np.float32 and mask.max() == 1.0
    px = br.project_points(pts, view) * [w / 640, h / 480]
    assert not np.isnan(px).any()
    ref = splat_reference(px, w, h)
    assert ref.sum() == pytest.approx(len(pts))  # mass conserved (all points interior)
    np.testing.assert_allclose(mask, ref / ref.max(), atol=1e-6)


def occupancy_reference(px, w, h):
    """Brute force: pixel (floor(u), floor(v)) and its 4 neighbours, per point."""
    occ = np.zeros((h, w), np.float32)
    for u, v in px:
        i, j = int(np.floor(u)), int(np.floor(v))
        for di, dj in ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)):
            if 0 <= i + di < w and 0 <= j + dj < h:
                occ[j + dj, i + di] = 1.0
    return occ


def test_occupancy_mask_matches_twin_and_many_views():
    obb = [0.0, 0.0, 0.2, 60.0, 8.0, 10.0, 6.0]
    pts = box_surface(obb, 1500, 6)
    q, t, _ = look_at([0.0, 0.0, 400.0], [0.0, 0.0, 0.0], up=(0.0, 1.0, 0.0))
    model, params = CAMERAS[4]
    view = {"name": "nadir", "model": model, "width": 640, "height": 480, "params": params, "qvec": q, "tvec": t}
    q2, t2, _ = look_at([0.0, -80.0, 20.0], [0.0, -200.0, 20.0])
    away = dict(view, name="DJI_0042.JPG", qvec=q2, tvec=t2)
    w, h = 80, 60
    mask = br.occupancy_mask(pts, view, w, h)
    assert mask.shape == (h, w) and mask.dtype == np.float32
    assert set(np.unique(mask)) == {0.0, 1.0}
    px = br.project_points(pts, view) * [w / 640, h / 480]
    np.testing.assert_array_equal(mask, occupancy_reference(px, w, h))
    with pytest.raises(br.InvalidInputError, match="DJI_0042.JPG"):
        br.occupancy_mask(pts, away, w, h)
    with pytest.warns(UserWarning, match="DJI_0042.JPG"):
        ms = br.occupancy_masks(pts, [view, away], w, h, on_empty="warn")
    assert ms.shape == (2, h, w)
    np.testing.assert_array_equal(ms[0], mask)
    assert ms[1].max() == 0.0


def test_splat_masks_empty_view_is_named():
    pts = box_surface([0.0, 0.0, 0.2, 60.0, 8.0, 10.0, 6.0], 1000, 7)
    model, params = CAMERAS[1]
    q1, t1, _ = look_at([0.0, -80.0, 20.0], [0.0, 0.0, 10.0])
    q2, t2, _ = look_at([0.0, -80.0, 20.0], [0.0, -200.0, 20.0])
    good = {"name": "good", "model": model, "width": 640, "height": 480, "params": params, "qvec": q1, "tvec": t1}
    away = {"name": "DJI_0042.JPG", "model": model, "width": 640, "height": 480, "params": params, "qvec": q2, "tvec": t2}
    with pytest.raises(br.InvalidInputError, match="DJI_0042.JPG"):
        br.splat_mask(pts, away, 32, 24)
    with pytest.raises(br.InvalidInputError, match="DJI_0042.JPG"):
        br.splat_masks(pts, [good, away], 32, 24)
    with pytest.warns(UserWarning, match="DJI_0042.JPG"):
        ms = br.splat_masks(pts, [good, away], 32, 24, on_empty="warn")
    assert ms.shape == (2, 24, 32)
    assert ms[0].max() == 1.0 and ms[1].max() == 0.0
    # The multi-view call gives the single-view masks.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_array_equal(ms[0], br.splat_mask(pts, good, 32, 24))
    with pytest.raises(br.InvalidInputError, match="unknown camera model"):
        br.splat_mask(pts, dict(good, model="NOPE"), 8, 8)
