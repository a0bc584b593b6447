"""tree bindings: parse/validate/assemble against an independent numpy expansion."""

import json
import math

import bridgerecon_rs as br
import numpy as np
import pytest


def cub(a, b, w=0.02, h=0.03, family=None):
    s = {"type": "cuboid", "a": list(a), "b": list(b), "w": w, "h": h}
    if family:
        s["family"] = family
    return ["shape", s]


def cyl(a, b, r=0.01, family=None):
    s = {"type": "cylinder", "a": list(a), "b": list(b), "r": r}
    if family:
        s["family"] = family
    return ["shape", s]


def truss():
    panel = ["split", cub([-1, -0.2, -0.4], [-0.5, -0.2, -0.4], family="chord"),
             cyl([-1, -0.2, -0.4], [-0.5, -0.2, -0.1], family="diagonal")]
    panels = ["similar", panel, {"type": "translate1d", "count": 4, "distance": 0.5, "dir": [1, 0, 0]}]
    plane = ["similar", panels, {"type": "reflect", "offset": 0.0, "normal": [0, 1, 0]}]
    fan = ["similar", cyl([0.1, 0, 0.3], [0.2, 0, -0.3], r=0.005, family="cable"),
           {"type": "translate2d", "count": 3, "d1": 0.05, "d2": 0.3,
            "dir1": [0, 0, 1], "dir2": [1, 0, 0]}]
    return {"format": "bridgerecon-tree", "version": 1, "root": ["split", plane, fan]}


OBB = [100.0, 50.0, math.pi / 2, 40.0, 8.0, 10.0, 20.0]


# --- an independent reference: expansion written from DESIGN.md in numpy ----------

def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def ref_expand(node):
    """List of (path, copy, kind, a, b, size) in the assembly order."""
    tag = node[0]
    if tag == "shape":
        s = node[1]
        size = [s["w"], s["h"]] if s["type"] == "cuboid" else [s["r"]]
        return [("", [], s["type"], np.array(s["a"], float), np.array(s["b"], float), size)]
    if tag == "split":
        out = []
        for step, child in (("/0", node[1]), ("/1", node[2])):
            out += [(step + p, c, k, a, b, z) for p, c, k, a, b, z in ref_expand(child)]
        return out
    inner = [("/s" + p, c, k, a, b, z) for p, c, k, a, b, z in ref_expand(node[1])]
    prm = node[2]
    out = []
    n = 2 if prm["type"] == "reflect" else prm["count"]
    for i in range(n):
        for p, c, k, a, b, z in inner:
            if prm["type"] == "translate1d":
                d = i * prm["distance"] * _unit(prm["dir"])
                a2, b2 = a + d, b + d
            elif prm["type"] == "translate2d":
                a2 = a + i * prm["d1"] * _unit(prm["dir1"])
                b2 = b + i * prm["d2"] * _unit(prm["dir2"])
            else:
                nn = _unit(prm["normal"])
                def mirror(x, nn=nn, off=prm["offset"]):
                    return x - 2 * (x @ nn - off) * nn

                a2, b2 = (mirror(a), mirror(b)) if i == 1 else (a, b)
            out.append((p, [i] + c, k, a2, b2, z))
    return out


def ref_world(p, obb):
    tx, ty, rz, _dx, _dy, tz, dz = obb
    c, s = math.cos(rz), math.sin(rz)
    q = np.asarray(p) * dz
    return np.array([c * q[0] - s * q[1] + tx, s * q[0] + c * q[1] + ty, q[2] + tz])


def _fix(p):
    return p if p else "/"


def test_assemble_matches_numpy_reference():
    doc = truss()
    comps = br.tree_assemble(doc, OBB, merge_tolerance=0.0)
    ref = ref_expand(doc["root"])
    assert len(comps) == len(ref) == 19
    for c, (p, copy, kind, a, b, size) in zip(comps, ref):
        assert c["path"] == _fix(p)
        assert c["copy"] == copy
        assert c["kind"] == kind
        np.testing.assert_allclose(c["local_vec"], np.concatenate([a, b, size]), atol=1e-12)
        wz = np.array(size) * OBB[6]
        want = np.concatenate([ref_world(a, OBB), ref_world(b, OBB), wz])
        np.testing.assert_allclose(c["world_vec"], want, atol=1e-9)
    # Hand-computed: component 13 = mirrored plane, panel 2, diagonal.
    assert comps[13]["family"] == "diagonal"
    np.testing.assert_allclose(comps[13]["world"]["a"], [96.0, 50.0, 2.0], atol=1e-9)
    np.testing.assert_allclose(comps[18]["world"]["b"], [100.0, 66.0, 4.0], atol=1e-9)


def test_assemble_uses_document_obb_and_dict_obb():
    doc = truss()
    text = br.tree_to_json(doc, obb=OBB)
    d = json.loads(text)
    assert d["obb"]["dz"] == 20.0
    a = br.tree_assemble(text, merge_tolerance=0.0)
    keys = ["tx", "ty", "rz", "dx", "dy", "tz", "dz"]
    b = br.tree_assemble(doc, dict(zip(keys, OBB)), merge_tolerance=0.0)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x["world_vec"], y["world_vec"])


def test_json_round_trip_and_canonical_form():
    doc = truss()
    text = br.tree_to_json(doc)
    assert br.tree_to_json(text) == text
    assert br.tree_from_json(text) == br.tree_from_json(doc)
    assert br.tree_from_json(json.dumps(doc["root"]))["root"] == br.tree_from_json(doc)["root"]
    assert br.TREE_FORMAT == "bridgerecon-tree" and br.TREE_VERSION == 1


def test_stats():
    s = br.tree_stats(truss())
    assert s["components"] == 19
    assert s["depth"] == 5
    assert (s["splits"], s["similars"], s["shapes"]) == (2, 3, 3)
    assert s["data_size"] == 8 * 8 + 11 * 7


@pytest.mark.parametrize(
    "mutate, exc, fragment",
    [
        (lambda r: r.__setitem__(0, "merge"), br.FormatError, '$.root[0]: unknown node type "merge"'),
        (lambda r: r[2][2].__setitem__("count", 0), br.InvalidInputError, "$.root[2][2].count"),
        (lambda r: r[2][2].__setitem__("count", 10001), br.InvalidInputError, "1..=10000"),
        (lambda r: r[2][2].__setitem__("dir1", [0, 0, 0]), br.InvalidInputError, "$.root[2][2].dir1: zero direction"),
        (lambda r: r[2][1][1].__setitem__("r", -1.0), br.InvalidInputError, "$.root[2][1][1].r: size must be > 0"),
        (lambda r: r[2][1][1].__setitem__("type", "sphere"), br.FormatError, 'unknown shape type "sphere"'),
        (lambda r: r.append(["shape"]), br.FormatError, "got 4 elements"),
    ],
)
def test_validation_errors_name_the_json_path(mutate, exc, fragment):
    doc = truss()
    mutate(doc["root"])
    with pytest.raises(exc, match=None) as e:
        br.tree_validate(doc)
    assert fragment in str(e.value)
    assert issubclass(exc, br.BridgeReconError)


def test_nan_is_rejected():
    doc = truss()
    doc["root"][2][2]["d1"] = float("nan")
    with pytest.raises(br.InvalidInputError, match="NaN/Inf"):
        br.tree_validate(doc)
    with pytest.raises(br.FormatError, match="invalid JSON"):
        br.tree_validate('["shape", {"type": "cylinder", "a": [0,0,0], "b": [1,0,0], "r": NaN}]')


def test_vec16_round_trip_and_layout():
    p = {"type": "translate2d", "count": 3, "d1": 0.05, "d2": 0.3, "dir1": [0, 0, 1], "dir2": [1, 0, 0]}
    v = br.similar_to_vec16(p)
    assert v.shape == (16,) and v.dtype == np.float64
    np.testing.assert_array_equal(v[:12], [0, 1, 0, 3, 0.05, 0.3, 0, 0, 1, 1, 0, 0])
    assert not v[12:].any()
    back = br.similar_from_vec16(v)
    assert back["type"] == "translate2d" and back["count"] == 3 and back["dir2"] == [1.0, 0.0, 0.0]
    r = br.similar_to_vec16({"type": "reflect", "offset": -0.5, "normal": [0, 1, 0]})
    np.testing.assert_array_equal(r[:7], [0, 0, 1, -0.5, 0, 1, 0])
    noisy = r.copy()
    noisy[2] = 0.6
    noisy[0] = 0.3
    assert br.similar_from_vec16(noisy)["type"] == "reflect"
    with pytest.raises(br.InvalidInputError):
        br.similar_from_vec16(np.zeros(15))


def test_reflect_twice_is_identity_against_numpy():
    rng = np.random.default_rng(7)
    for _ in range(20):
        a, b = rng.normal(size=3), rng.normal(size=3)
        prm = {"type": "reflect", "offset": float(rng.normal()), "normal": rng.normal(size=3).tolist()}
        doc = ["similar", ["similar", cyl(a.tolist(), b.tolist()), prm], prm]
        comps = br.tree_assemble(doc, merge_tolerance=0.0)
        assert [c["copy"] for c in comps] == [[0, 0], [0, 1], [1, 0], [1, 1]]
        np.testing.assert_allclose(comps[3]["local_vec"], comps[0]["local_vec"], atol=1e-12)
        np.testing.assert_allclose(comps[1]["local_vec"], comps[2]["local_vec"], atol=1e-12)


def test_merge_distances_paper_example():
    t = lambda d: {"type": "translate1d", "count": 2, "distance": d, "dir": [1, 0, 0]}
    leaf = cub([0, 0, 0], [0.1, 0, 0])
    doc = ["split", ["similar", leaf, t(0.121)], ["similar", leaf, t(0.117)]]
    text, n = br.tree_merge_distances(doc, 0.005)
    assert n == 2
    root = json.loads(text)["root"]
    assert root[1][2]["distance"] == pytest.approx(0.119)
    assert root[2][2]["distance"] == pytest.approx(0.119)
    assert br.tree_merge_distances(doc, 0.001)[1] == 0
    merged = br.tree_assemble(doc)
    exact = br.tree_assemble(doc, merge_tolerance=0.0)
    assert merged[1]["local_vec"][0] == pytest.approx(0.119)
    assert exact[1]["local_vec"][0] == pytest.approx(0.121)


def test_compare():
    gt = truss()
    same = br.tree_compare(gt, gt)
    assert same["structure_match"] and same["edit_distance"] == 0
    assert same["node_type_accuracy"] == 1.0 and same["mean_shape_error"] == 0.0
    pred = json.loads(json.dumps(gt))
    pred["root"][1] = pred["root"][1][1]  # drop the reflection
    c = br.tree_compare(pred, gt)
    assert not c["structure_match"]
    assert c["edit_distance"] == 1
    assert (c["pred_components"], c["gt_components"], c["component_count_error"]) == (11, 19, -8)


def test_flatten_level_order():
    flat = br.tree_flatten(truss())
    assert [n["path"] for n in flat[:3]] == ["/", "/0", "/1"]
    assert [n["level"] for n in flat] == sorted(n["level"] for n in flat)
    assert flat[0]["parent"] == -1 and flat[0]["children"] == [1, 2]
    sims = [n for n in flat if n["type"] == 1]
    assert len(sims) == 3 and all(n["similar"].shape == (16,) for n in sims)
    shapes = [n for n in flat if n["type"] == 2]
    assert {n["family"] for n in shapes} == {"chord", "diagonal", "cable"}
    for n in flat[1:]:
        assert n["index"] in flat[n["parent"]]["children"]


def test_clamp_to_box_cuts_runaway_translations():
    beam = {"type": "cuboid", "a": [-1.0, 0.0, 0.0], "b": [-0.9, 0.0, 0.0], "w": 0.02, "h": 0.02}
    doc = ["similar", ["shape", beam],
           {"type": "translate1d", "count": 140, "distance": 0.1, "dir": [1.0, 0.0, 0.0]}]
    # box 2.0 long, 1.0 wide and high in the local frame (dx/dz = 2): bounds ±(1.05·1 + 0.02)
    obb = [0.0, 0.0, 0.0, 200.0, 100.0, 0.0, 100.0]
    out, clamps = br.tree_clamp_to_box(doc, obb)
    assert clamps == [{"path": "/", "from": 140, "to": 20, "step_scale": 1.0}]
    comps = br.tree_assemble(out)
    assert len(comps) == 20
    again, none = br.tree_clamp_to_box(out, obb)
    assert none == [] and json.loads(again) == json.loads(out)
    with pytest.raises(br.InvalidInputError, match="7 numbers"):
        br.tree_clamp_to_box(doc, obb[:6])


def test_clamp_to_box_draws_a_fan_together_instead():
    # a fan of 15 cables whose tower ends climb 0.03 a copy from z = 0.41: above the
    # bounds (1.05 * 0.5 + 0.02 = 0.545) from copy 5 on
    cable = {"type": "cylinder", "a": [0.02, 0.0, 0.41], "b": [0.22, 0.0, -0.18], "r": 0.002}
    fan = {"type": "translate2d", "count": 15, "d1": 0.03, "d2": 0.13,
           "dir1": [0.0, 0.0, 1.0], "dir2": [1.0, 0.0, 0.0]}
    obb = [0.0, 0.0, 0.0, 400.0, 40.0, 0.0, 100.0]
    out, clamps = br.tree_clamp_to_box(["similar", ["shape", cable], fan], obb)
    assert clamps == [{"path": "/", "from": 15, "to": 15, "step_scale": pytest.approx(4 / 14)}]
    comps = br.tree_assemble(out)
    assert len(comps) == 15
    tops = sorted(c["local"]["a"][2] for c in comps)
    assert tops[0] == pytest.approx(0.41) and tops[-1] == pytest.approx(0.41 + 4 * 0.03)
    assert max(c["local"]["b"][0] for c in comps) == pytest.approx(0.22 + 4 * 0.13)


def test_drop_duplicate_leaves_keeps_one_of_a_repeated_chain():
    # a chain that repeats one cable (last copy the other way round, a little off)
    # beside the truss: the repeats go, the truss's parts and copies stay
    chain = cyl([0.1, 0, 0.3], [0.2, 0, -0.3])
    for k in range(5):
        a, b = [0.1 + 0.001 * k, 0, 0.3], [0.2, 0, -0.3]
        chain = ["split", chain, cyl(b, a) if k == 4 else cyl(a, b)]
    doc = truss()
    doc["root"] = ["split", doc["root"], chain]
    n_before = br.tree_stats(doc)["components"]
    out, dropped = br.tree_drop_duplicate_leaves(doc, 0.02)
    assert dropped == 5
    assert br.tree_stats(out)["components"] == n_before - 5
    assert json.loads(out)["root"][1] == truss()["root"]
    assert json.loads(out)["root"][2] == cyl([0.1, 0, 0.3], [0.2, 0, -0.3])
    # a tolerance finer than the repeats' spread splits them into a run of 4 (its 3
    # repeats go) and a pair (it stays); 0 keeps all
    assert br.tree_drop_duplicate_leaves(doc, 0.0025)[1] == 3
    assert br.tree_drop_duplicate_leaves(doc, 0.0)[1] == 0


def test_snap_directions_gives_reflection_normals_their_own_angle():
    # a row of beams mirrored about a plane whose decoded normal is 0.47 rad off x,
    # the row's direction as far off: only the normal turns, at 0.8 rad and not at 0.4
    beam = {"type": "cuboid", "a": [-1.0, 0.0, 0.0], "b": [-0.9, 0.0, 0.0], "w": 0.02, "h": 0.02}
    off = [0.673, 0.272, -0.21]
    row = ["similar", ["shape", beam], {"type": "translate1d", "count": 3, "distance": 0.1, "dir": off}]
    doc = ["similar", row, {"type": "reflect", "offset": 0.0, "normal": off}]
    for args in [(0.2,), (0.2, 0.4), (0.0, 0.0)]:
        out, n = br.tree_snap_directions(doc, *args)
        assert n == 0 and json.loads(out)["root"] == doc
    out, n = br.tree_snap_directions(doc, 0.2, 0.8)
    assert n == 1
    root = json.loads(out)["root"]
    assert root[2]["normal"] == [1.0, 0.0, 0.0] and root[1][2]["dir"] == off
    # mirrored about x = 0: each copy's reflection is the point (-x, y, z)
    comps = br.tree_assemble(out)
    ends = {tuple(np.round(c["world_vec"][:6], 9)) for c in comps}
    assert len(comps) == 6
    for e in ends:
        m = (-e[0], e[1], e[2], -e[3], e[4], e[5])
        assert tuple(np.round(m, 9)) in ends
