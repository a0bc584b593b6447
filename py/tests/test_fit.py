"""tree_fit_to_points: a decoded tree's numbers fitted to a cloud, as recon does, checked
against the truth the cloud was sampled from (distances by scipy's cKDTree)."""

import json

import bridgerecon_rs as br
import numpy as np
import pytest
from scipy.spatial import cKDTree

#: A box 10 long, 2 wide and 1 high: bridge-local coordinates are its metres.
OBB = [0.0, 0.0, 0.0, 10.0, 2.0, 0.5, 1.0]


def cub(a, b, w, h):
    return ["shape", {"type": "cuboid", "a": list(a), "b": list(b), "w": w, "h": h}]


def bridge(deck_z=0.2, beam_x=-4.0, pier_x=-3.0, pier_step=2.0):
    """A deck plate on 21 cross beams 0.4 apart and 4 piers 2 apart (26 components)."""
    deck = cub((-4.0, 0.0, deck_z), (4.0, 0.0, deck_z), 1.5, 0.1)
    beam = cub((beam_x, -0.7, 0.12), (beam_x, 0.7, 0.12), 0.05, 0.06)
    beams = ["similar", beam, {"type": "translate1d", "count": 21, "distance": 0.4, "dir": [1, 0, 0]}]
    pier = cub((pier_x, 0.0, -0.35), (pier_x, 0.0, 0.09), 0.3, 0.3)
    piers = ["similar", pier, {"type": "translate1d", "count": 4, "distance": pier_step, "dir": [1, 0, 0]}]
    root = ["split", deck, ["split", beams, piers]]
    return {"format": "bridgerecon-tree", "version": 1, "root": root}


def surface(tree, n, seed, tmp_path):
    ply = tmp_path / f"s{seed}.ply"
    br.export_tree(tree, [0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 1.0], ply=str(ply))
    v, f = br.read_mesh(str(ply))
    return br.sample_surface(v, f.astype(np.int64), n, seed)


def chamfer(a, b):
    return 0.5 * (cKDTree(b).query(a)[0].mean() + cKDTree(a).query(b)[0].mean())


def parts(doc):
    """The deck, (beam, its row), (pier, its row)."""
    root = json.loads(doc)["root"] if isinstance(doc, str) else doc["root"]
    rows = root[2]
    return root[1][1], (rows[1][1][1], rows[1][2]), (rows[2][1][1], rows[2][2])


def fill(row):
    """A translate-1D row's step over its copy's extent along it (an independent
    reading of ``FitOptions::min_row_fill``: sections reach along the row as far as
    the member leans off it)."""
    child, p = row
    u = np.asarray(p["dir"], dtype=float)
    u /= np.linalg.norm(u)
    a, b = np.asarray(child["a"]), np.asarray(child["b"])
    axis = b - a
    lean = np.sqrt(max(0.0, 1.0 - (axis @ u / np.linalg.norm(axis)) ** 2))
    half = 0.5 * max(child["w"], child["h"]) * lean
    return p["distance"] / (abs((b - a) @ u) + 2 * half)


def test_a_misplaced_pier_row_comes_back_onto_the_cloud_it_was_sampled_from(tmp_path):
    truth = bridge()
    cloud = surface(truth, 20000, 1, tmp_path)
    decoded = bridge(beam_x=-3.9, pier_x=-2.85, pier_step=2.06)
    fitted, rep = br.tree_fit_to_points(decoded, cloud, OBB)
    g = surface(truth, 20000, 2, tmp_path)
    before = chamfer(surface(decoded, 20000, 3, tmp_path), g)
    after = chamfer(surface(fitted, 20000, 3, tmp_path), g)
    assert after < 0.9 * before, (before, after)
    assert rep["cost_after"] < rep["cost_before"]
    assert rep["cloud_points"] == 20000 and rep["ground_points"] == 0  # under the 24k default
    assert rep["components_before"] == 26
    deck, _, (pier, piers) = parts(fitted)
    assert abs(pier["a"][0] + 3.0) < 0.01 and abs(piers["distance"] - 2.0) < 0.01, piers
    assert abs(deck["a"][2] - 0.2) < 0.02 and abs(deck["b"][0] - 4.0) < 0.15, deck


def test_the_costs_truncations_are_the_callers_to_set(tmp_path):
    truth = bridge()
    cloud = surface(truth, 20000, 1, tmp_path)
    decoded = bridge(beam_x=-3.9, pier_x=-2.85, pier_step=2.06)
    _, rep = br.tree_fit_to_points(decoded, cloud, OBB)
    _, same = br.tree_fit_to_points(decoded, cloud, OBB, truncate=0.03, model_truncate=0.1, area_weighted=False)
    _, tight = br.tree_fit_to_points(decoded, cloud, OBB, truncate=0.01, model_truncate=0.0)
    # the defaults are recon's; a tighter truncation prices the decoded tree's misses lower
    assert same["cost_before"] == rep["cost_before"] and same["cost_after"] == rep["cost_after"]
    assert tight["cost_before"] < rep["cost_before"]


def test_the_truth_stays_where_it_is(tmp_path):
    truth = bridge()
    # every other point of the 20k (from all of them the truth's deck grows 0.03 and its
    # piers reach 0.075 into it, the cost 0.2 % lower: ties within the model side's
    # sampling, hidden inside the deck)
    fitted, rep = br.tree_fit_to_points(truth, surface(truth, 20000, 1, tmp_path), OBB, cloud_points=10000)
    assert rep["components_after"] == 26 and rep["cost_after"] <= rep["cost_before"]
    assert json.loads(fitted)["root"] == truth["root"]


def segments(length, count=10, step=0.8):
    """A deck of ``count`` slabs ``length`` long, ``step`` apart, on 4 piers."""
    seg = cub((-4.0, 0.0, 0.2), (-4.0 + length, 0.0, 0.2), 1.5, 0.1)
    deck = ["similar", seg, {"type": "translate1d", "count": count, "distance": step, "dir": [1, 0, 0]}]
    pier = cub((-3.0, 0.0, -0.35), (-3.0, 0.0, 0.09), 0.3, 0.3)
    piers = ["similar", pier, {"type": "translate1d", "count": 4, "distance": 2.0, "dir": [1, 0, 0]}]
    return {"format": "bridgerecon-tree", "version": 1, "root": ["split", deck, piers]}


def slab_row(doc):
    root = json.loads(doc)["root"]
    return root[1][1][1], root[1][2]


def test_a_kept_rows_copies_do_not_grow_into_one_another_past_the_fill_limit(tmp_path):
    """Slabs 0.1 long, 0.8 apart, on the cloud of one continuous deck: kept, they grow
    to fill the row (fill 1: end to end); with the limit at 2 a kept row stops at 2,
    a row not kept does not."""
    cloud = surface(segments(8.0, count=1), 20000, 1, tmp_path)
    decoded = segments(0.1)
    assert fill(slab_row(json.dumps(decoded))) == pytest.approx(8.0)
    free, _ = br.tree_fit_to_points(decoded, cloud, OBB, keep=["/0"], min_row_fill=0.0)
    assert fill(slab_row(free)) < 1.3
    held, _ = br.tree_fit_to_points(decoded, cloud, OBB, keep=["/0"], min_row_fill=2.0)
    assert 2.0 - 1e-9 <= fill(slab_row(held)) < 2.6
    # (from every other point of the cloud: from all 20k the free row ends at 267 slabs,
    # its fill 2.005, as unlimited but for the limit's side of 2)
    unkept, _ = br.tree_fit_to_points(decoded, cloud, OBB, min_row_fill=2.0, cloud_points=10000)
    assert fill(slab_row(unkept)) < 2.0  # (here by its count and step: 201 slabs)


def test_rows_kept_keep_their_count_and_step(tmp_path):
    """The rows recon read from the cloud (``keep``) keep their copy counts and steps
    while their members still move."""
    cloud = surface(bridge(), 20000, 1, tmp_path)
    decoded = bridge(beam_x=-3.9, pier_x=-2.85, pier_step=2.06)
    free, _ = br.tree_fit_to_points(decoded, cloud, OBB)
    assert parts(free)[1][1]["count"] != 21
    kept, rep = br.tree_fit_to_points(decoded, cloud, OBB, keep=["/1/0", "/1/1"])
    _, (_, beams), (pier, piers) = parts(kept)
    assert (beams["count"], beams["distance"]) == (21, 0.4)
    assert (piers["count"], piers["distance"]) == (4, 2.06)
    assert abs(pier["a"][0] + 2.85) > 0.02  # the pier still moved
    assert rep["components_after"] == 26


def test_the_ground_under_the_bridge_is_left_out_of_the_fit(tmp_path):
    truth = bridge()
    cloud = surface(truth, 20000, 1, tmp_path)
    gx, gy = np.meshgrid(np.linspace(-4.9, 4.9, 200), np.linspace(-0.9, 0.9, 40))
    ground = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, -0.49)], axis=1)
    decoded = bridge(beam_x=-3.9, pier_x=-2.85, pier_step=2.06)
    both = np.concatenate([cloud, ground])
    fitted, rep = br.tree_fit_to_points(decoded, both, OBB, cloud_points=30000)
    assert rep["ground_points"] >= 0.9 * len(ground)
    _, _, (pier, piers) = parts(fitted)
    assert abs(pier["a"][0] + 3.0) < 0.01 and abs(piers["distance"] - 2.0) < 0.01, piers
    assert pier["a"][2] > -0.4, pier  # not pulled down onto the ground


def test_the_evaluations_are_bounded_and_the_cloud_thinned(tmp_path):
    cloud = surface(bridge(), 20000, 1, tmp_path)
    _, rep = br.tree_fit_to_points(
        bridge(pier_x=-2.85), cloud, OBB, cloud_points=5000, max_evaluations=40
    )
    assert rep["evaluations"] <= 40 + 8  # a move's evaluations finish their round
    assert 2500 < rep["cloud_points"] <= 5000  # evenly by index: every 4th of 20000


@pytest.mark.parametrize(
    "change, word",
    [
        ({"points": np.array([[0.0, 0.0, np.nan]])}, "points"),
        ({"points": np.zeros((0, 3))}, "cloud"),
        ({"points": np.zeros((5, 2))}, "points"),
        ({"obb": OBB[:6]}, "obb"),
        ({"max_section_growth": 0.5}, "max_section_growth"),
        ({"max_evaluations": 0}, "max_evaluations"),
        ({"min_row_fill": -1.0}, "min_row_fill"),
        ({"truncate": 0.0}, "truncate"),
        ({"truncate": 0.5}, "truncate"),
        ({"model_truncate": -0.1}, "model_truncate"),
        ({"model_truncate": float("nan")}, "model_truncate"),
    ],
)
def test_bad_input_is_refused_by_name(change, word):
    args = {"points": np.zeros((10, 3)), "obb": OBB}
    kw = {k: v for k, v in change.items() if k not in args}
    args.update({k: v for k, v in change.items() if k in args})
    with pytest.raises(br.InvalidInputError, match=word):
        br.tree_fit_to_points(bridge(), args["points"], args["obb"], **kw)


#: A box 1000 m long, 200 m wide and 100 m high: a local unit is 100 m.
BIG = [0.0, 0.0, 0.0, 1000.0, 200.0, 50.0, 100.0]


def mirrored(x_plane, y_plane):
    """A deck 800 m long with a girder 30 m off its axis mirrored across it, and a
    tower 250 m from the middle mirrored across the bridge."""
    deck = cub((-4.0, 0.0, 0.0), (4.0, 0.0, 0.0), 0.8, 0.05)
    girder = cub((-4.0, 0.3, -0.06), (4.0, 0.3, -0.06), 0.05, 0.08)
    girders = ["similar", girder, {"type": "reflect", "normal": [0, 1, 0], "offset": y_plane}]
    tower = cub((2.5, 0.0, -0.5), (2.5, 0.0, 0.5), 0.3, 0.08)
    towers = ["similar", tower, {"type": "reflect", "normal": [1, 0, 0], "offset": x_plane}]
    return {"format": "bridgerecon-tree", "version": 1, "root": ["split", deck, ["split", girders, towers]]}


def planes(doc):
    root = json.loads(doc)["root"]
    return root[2][2][2]["offset"], root[2][1][2]["offset"]


def test_mirror_planes_are_set_where_the_cloud_mirrors_itself_and_kept(tmp_path):
    cloud = surface(mirrored(0.0, 0.0), 30000, 1, tmp_path)
    decoded = mirrored(0.12, 0.05)
    moved, changes = br.tree_set_mirror_planes(decoded, cloud, BIG)
    assert sorted((c["path"], c["axis"]) for c in changes) == [("/1/0", "y"), ("/1/1", "x")]
    x, y = planes(moved)
    assert abs(x) * 100 <= 0.5 and abs(y) * 100 <= 0.5, (x, y)  # within a metre's bin
    by = {c["axis"]: c["plane_m"] for c in changes}
    assert by["x"][0] == pytest.approx(12.0) and by["y"][0] == pytest.approx(5.0)
    # the fit keeps a plane read so; left free it may move it
    kept, _ = br.tree_fit_to_points(moved, cloud, BIG, keep=[c["path"] for c in changes])
    assert planes(kept) == (x, y)
    # planes already there move no more, and far from the middle (a tower's own) not at all
    again, none = br.tree_set_mirror_planes(moved, cloud, BIG)
    assert none == [] and planes(again) == (x, y)
    _, far = br.tree_set_mirror_planes(mirrored(2.5, 0.0), cloud, BIG)
    assert far == []


def test_mirror_planes_refuse_bad_points():
    with pytest.raises(br.InvalidInputError, match="points"):
        br.tree_set_mirror_planes(mirrored(0.0, 0.0), np.array([[0.0, np.nan, 0.0]]), BIG)
    with pytest.raises(br.InvalidInputError, match="obb"):
        br.tree_set_mirror_planes(mirrored(0.0, 0.0), np.zeros((4, 3)), BIG[:5])


def looking_down(centres):
    """``tree_fit_to_points``' ``views``: pinhole cameras at ``centres`` (world)
    looking straight down (COLMAP: x right, y down, z forward; the world-to-camera
    rotation a half turn about x, quaternion (0, 1, 0, 0))."""
    c = np.asarray(centres, dtype=float)
    return {
        "qvec": np.tile([0.0, 1.0, 0.0, 0.0], (len(c), 1)),
        "tvec": np.stack([-c[:, 0], c[:, 1], c[:, 2]], axis=1),
        "camera_model": "PINHOLE",
        "camera_params": np.array([150.0, 150.0, 200.0, 150.0]),
        "width": 400,
        "height": 300,
    }


def deck_only():
    return {"format": "bridgerecon-tree", "version": 1, "root": cub((-4.0, 0.0, 0.2), (4.0, 0.0, 0.2), 1.5, 0.1)}


def test_surfaces_no_camera_sees_count_less_in_the_fit(tmp_path):
    # the cloud holds the deck's top only, as cameras above see it
    pts = surface(deck_only(), 20000, 1, tmp_path)
    top = pts[pts[:, 2] > 0.25 - 1e-6]
    assert len(top) > 2000
    views = looking_down([[-1.0, 0.0, 5.0], [1.0, 0.0, 5.0]])

    def height(doc):
        return json.loads(doc)["root"][1]["h"]

    plain, _ = br.tree_fit_to_points(deck_only(), top, OBB, ground=False)
    seen, _ = br.tree_fit_to_points(
        deck_only(), top, OBB, ground=False, views=views, visibility={"hidden_weight": 0.0}
    )
    half, _ = br.tree_fit_to_points(deck_only(), top, OBB, ground=False, views=views)
    # every point counting, the deck thins towards its top; its sides and underside
    # left out, it keeps its depth; at half weight (the default) it thins less
    assert height(plain) < 0.06, plain
    assert height(seen) > 0.09, seen
    assert height(plain) <= height(half) <= height(seen)
    # cameras that see none of it (looking down from far off to the side) weigh every
    # point alike: the model's side is the plain mean again
    away, _ = br.tree_fit_to_points(
        deck_only(), top, OBB, ground=False, views=looking_down([[60.0, 0.0, 5.0], [61.0, 0.0, 5.0]])
    )
    assert height(away) == pytest.approx(height(plain))


@pytest.mark.parametrize(
    "change, word",
    [
        ({"tvec": np.zeros((3, 3))}, "same number of rows"),
        ({"qvec": np.zeros((2, 3))}, "qvec"),
        ({"camera_model": "FISHEYE_42"}, "unknown camera model"),
        ({"camera_params": np.array([1.0, 2.0])}, "parameters"),
        ({"width": 0}, "image size"),
        ({"visibility": {"hidden_weight": 2.0}}, "hidden_weight"),
        ({"visibility": {"sharpness": 1.0}}, "unknown option"),
        ({"visibility": {"min_views": "two"}}, "min_views"),
        ({"visibility": {"occlusion": "yes"}}, "occlusion"),
    ],
)
def test_bad_views_are_refused_by_name(change, word):
    views = looking_down([[-1.0, 0.0, 5.0], [1.0, 0.0, 5.0]])
    vis = change.pop("visibility", None)
    views.update(change)
    with pytest.raises(br.InvalidInputError, match=word):
        br.tree_fit_to_points(deck_only(), np.zeros((10, 3)), OBB, views=views, visibility=vis)


def test_views_without_their_poses_are_refused_by_name():
    v = looking_down([[0.0, 0.0, 5.0]])
    del v["tvec"]
    with pytest.raises(br.InvalidInputError, match="tvec"):
        br.tree_fit_to_points(deck_only(), np.zeros((10, 3)), OBB, views=v)


def tower(z0, z1):
    """An irregular block (a solid 4³ grid) 0.1 wide from z0 to z1."""
    return [
        "shape",
        {"type": "irregular", "min": [2.0, -0.05, z0], "max": [2.1, 0.05, z1], "resolution": [4, 4, 4],
         "occupancy": [1.0] * 64},
    ]


def test_towers_are_stretched_to_the_box_and_keep_their_height(tmp_path):
    doc = {"format": "bridgerecon-tree", "version": 1,
           "root": ["split", deck_only()["root"], ["split", tower(-0.42, 0.45), tower(-0.5, -0.3)]]}
    set_, changes = br.tree_set_tall_heights(doc)
    # the tall one only, its foot and top as decoded
    assert [c["path"] for c in changes] == ["/1/0"]
    assert changes[0]["z"] == pytest.approx([-0.42, 0.45])
    root = json.loads(set_)["root"]
    t = root[2][1][1]
    lin, tr = np.asarray(t["placement"]["linear"]), np.asarray(t["placement"]["translation"])
    z = [lin[2] @ np.array([x, y, zz]) + tr[2] for x in (2.0, 2.1) for y in (-0.05, 0.05) for zz in (-0.42, 0.45)]
    assert min(z) == pytest.approx(-0.5) and max(z) == pytest.approx(0.5)
    assert "placement" not in root[2][2][1], "the short block stays as it was"
    # a second call changes nothing; a bad share is refused
    assert br.tree_set_tall_heights(set_)[1] == []
    with pytest.raises(br.InvalidInputError, match="min_span"):
        br.tree_set_tall_heights(doc, min_span=0.0)
    # the fit keeps the height of a tower kept with "@z" where the cloud shows its
    # middle only; left free it shortens
    truth = {"format": "bridgerecon-tree", "version": 1, "root": tower(-0.5, 0.5)}
    pts = surface(truth, 20000, 2, tmp_path)
    middle = pts[np.abs(pts[:, 2]) < 0.2]
    one = {"format": "bridgerecon-tree", "version": 1, "root": tower(-0.5, 0.5)}

    def span(doc):
        g = json.loads(doc)["root"][1]
        p = g.get("placement", {"linear": np.eye(3).tolist(), "translation": [0, 0, 0]})
        lin, tr = np.asarray(p["linear"]), np.asarray(p["translation"])
        z = [lin[2] @ np.array([x, y, zz]) + tr[2] for x in (2.0, 2.1) for y in (-0.05, 0.05) for zz in (-0.5, 0.5)]
        return max(z) - min(z)

    kept, _ = br.tree_fit_to_points(one, middle, OBB, ground=False, keep=["/@z"])
    free, _ = br.tree_fit_to_points(one, middle, OBB, ground=False)
    assert span(kept) == pytest.approx(1.0)
    assert span(free) < 0.8
