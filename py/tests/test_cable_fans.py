"""A cable-stayed bridge's fans set from the points above its deck
(tree_set_cable_fans, what recon and the evaluation do after the deck's panels),
against the generator's own cables."""

import json

import bridgerecon_rs as rs
import numpy as np
import pytest
from treewalk import SAMPLE as BASE
from treewalk import translations

SAMPLE = {**BASE, "deck_cables": True}


def _fans(root):
    return translations(root, "translate2d")


def _set_fans(doc, d, cables=None, fine=None):
    """``tree_set_cable_fans`` on sample ``d``'s cells (or ``cables`` and ``fine`` in
    their place), the fine rows given, as recon and the evaluation read them."""
    cables = d["cables"] if cables is None else cables
    fine = d["cables_fine"] if fine is None else fine
    return rs.tree_set_cable_fans(
        doc,
        cables.ravel().tolist(),
        d["cables_base"],
        d["strip"].ravel().tolist(),
        d["obb"].tolist(),
        cables_fine=fine.ravel().tolist(),
    )


def _as_decoded(d):
    """The true tree with its fans as a decoder gives them: 5 stays too many, 1.3 times
    the step, the first deck anchor 5 m off, the tower anchors 8 m low and 3 m off."""
    doc = json.loads(d["tree_json"])
    fans = _fans(doc["root"])
    assert fans
    dz = d["obb"][6]
    for _, node in fans:
        p = node[2]
        n = p["count"]
        p["count"] = n + 5
        p["d2"] *= 1.3
        p["d1"] *= (n - 1) / (n + 4)
        node[1][1]["b"][0] += 5.0 / dz * p["dir2"][0]
        node[1][1]["a"][0] += 3.0 / dz
        node[1][1]["a"][2] -= 8.0 / dz
    return doc, fans


# seed 5: a fan of 8 on a box girder; 11: a fan of 13 on a box girder; 12: a semi-fan
# of 8 on a truss; 20: a fan of 28 on a box girder; 8: a fan of 17 whose far stays
# show in the cloud's upper rows only
@pytest.mark.parametrize("seed", [5, 11, 12, 20, 8])
def test_miscounted_fans_get_the_generators_stays_back(seed):
    d = rs.synth_training_sample(seed, **SAMPLE)
    assert json.loads(d["params_json"])["family"].startswith("cable_stayed")
    assert d["cables"].shape == (2, 12, 2048) and d["cables"].sum() > 0
    # the fine rows: the same points, four quarter-metre rows to each metre row
    assert d["cables_fine"].shape == (2, 48, 2048)
    assert np.array_equal(d["cables_fine"].reshape(2, 12, 4, 2048).sum(axis=2), d["cables"])
    truth = json.loads(d["tree_json"])
    dz = d["obb"][6]
    doc, fans = _as_decoded(d)
    out, changes = _set_fans(doc, d)
    assert sorted(c["path"] for c in changes) == sorted(p for p, _ in fans)
    true_fans = dict(_fans(truth["root"]))
    for c in changes:
        t = true_fans[c["path"]]
        assert c["count"] == [t[2]["count"] + 5, t[2]["count"]]
        assert c["step_m"][1] == pytest.approx(t[2]["d2"] * dz, rel=0.03)
        assert c["first_m"][1] == pytest.approx(abs(t[1][1]["b"][0]) * dz, abs=2.0)
        assert len(c["anchors_m"]) >= 0.7 * t[2]["count"]
    # the tower anchors read from where the cables' points gather
    assert all(c["tower_m"] is not None for c in changes)
    # every component back, each stay's deck anchor within a quarter step of its place
    # and its tower anchor within 0.06 box heights, 0.04 on average
    step = {p: n[2]["d2"] * dz for p, n in true_fans.items()}
    cmp = rs.tree_compare(out, d["tree_json"])
    assert cmp["structure_match"] and cmp["pred_components"] == d["components"]
    got = {(c["path"], tuple(c["copy"])): c for c in rs.tree_assemble(out, merge_tolerance=0)}
    off, tops = [], []
    for c in rs.tree_assemble(d["tree_json"], merge_tolerance=0):
        if c["family"] == "cable":
            g = got[(c["path"], tuple(c["copy"]))]
            e = np.hypot(*(np.asarray(g["world"]["b"][:2]) - c["world"]["b"][:2]))
            off.append(e / step[c["path"].rsplit("/s", 1)[0] or "/"])
            tops.append(np.linalg.norm(np.subtract(g["world"]["a"], c["world"]["a"])))
            assert tops[-1] < 0.06 * dz, (c["path"], c["copy"], tops[-1])
    assert max(off) < 0.25
    assert np.mean(tops) < 0.04 * dz


# seed 11: a fan of 13, 20: a fan of 28, each on a box girder
@pytest.mark.parametrize("seed", [11, 20])
def test_a_fan_decoded_short_is_read_out_to_where_its_stays_end(seed):
    # the decoder's fans reaching not half as far as the true ones (the first stay
    # and the step right): their stays are looked for to halfway to the next tower
    # (the middle, the box's end), not to just beyond the decoded last one
    d = rs.synth_training_sample(seed, **SAMPLE)
    doc = json.loads(d["tree_json"])
    fans = _fans(doc["root"])
    truth = {p: n[2]["count"] for p, n in _fans(json.loads(d["tree_json"])["root"])}
    for _, node in fans:
        p = node[2]
        n = p["count"]
        p["count"] = m = n // 2 - 1
        p["d1"] *= (m - 1) / (n - 1)
    _, changes = _set_fans(doc, d)
    assert sorted(c["path"] for c in changes) == sorted(p for p, _ in fans)
    for c in changes:
        assert c["count"] == [truth[c["path"]] // 2 - 1, truth[c["path"]]], c
        assert c["face_from"] == "cables" and c["range_from"] == "towers"
        lo, hi = sorted(c["range_m"])
        assert all(lo <= a <= hi for a in c["anchors_m"])


def test_what_the_cloud_does_not_show_is_not_invented():
    # seed 8: a fan of 17, its deck anchors out to 236 m from the middle; with the
    # cloud's points beyond 192 m taken away (its far 6 stays' feet) the longest run
    # seen is read, short of the truth, every anchor on a stay
    d = rs.synth_training_sample(8, **SAMPLE)
    dz, half_m = d["obb"][6], 0.5 * d["obb"][3]
    cables, fine = d["cables"].copy(), d["cables_fine"].copy()
    x_m = (np.arange(cables.shape[2]) + 0.5) * half_m / cables.shape[2]
    cables[:, :, x_m > 192.0] = 0.0
    fine[:, :, x_m > 192.0] = 0.0
    doc, _ = _as_decoded(d)
    _, changes = _set_fans(doc, d, cables, fine)
    (c,) = changes
    ((_, node),) = _fans(json.loads(d["tree_json"])["root"])
    p = node[2]
    true = abs(node[1][1]["b"][0]) * dz - np.arange(p["count"]) * p["d2"] * dz
    assert true.max() > 230.0 and (true > 192.0).sum() >= 5
    assert c["count"][1] < p["count"]
    for a in c["anchors_m"]:
        assert a < 192.0 and np.abs(true - a).min() < 0.25 * p["d2"] * dz, a
    # seed 3: a harp of 25, its tower anchors spread over most of the tower; with the
    # decoded ones misplaced its reading is one stay long at the far end
    d = rs.synth_training_sample(3, **SAMPLE)
    doc, _ = _as_decoded(d)
    _, changes = _set_fans(doc, d)
    assert [abs(c["count"][1] - 25) <= 1 for c in changes] == [True]


# seed 1: two towers' fans of 16, the far tower's read short (their outer stays
# missed); 27: two of 6, the far one read as 4 peaks 2.7 m apart (regular, but a
# step not a tenth of the near one's 50 m)
@pytest.mark.parametrize("seed", [1, 27])
def test_the_fans_of_a_bridge_share_the_count_of_its_longest_regular_fan(seed):
    d = rs.synth_training_sample(seed, **SAMPLE)
    truth = dict(_fans(json.loads(d["tree_json"])["root"]))
    assert len(truth) >= 2 and len({n[2]["count"] for n in truth.values()}) == 1
    dz = d["obb"][6]
    _, changes = _set_fans(d["tree_json"], d)
    assert sorted(c["path"] for c in changes) == sorted(truth)
    shared = [c for c in changes if c["count_from"] == "regular fans"]
    own = [c for c in changes if c["count_from"] == "anchors"]
    assert shared and own
    for c in own:  # the template: regular, its own count
        dev, seen = c["fit"]
        assert dev <= 0.15 and seen >= 0.75, c
    for c in changes:
        t = truth[c["path"]][2]
        assert c["count"][1] == t["count"], c
        assert c["step_m"][1] == pytest.approx(t["d2"] * dz, rel=0.03)
    # a fan read irregular, or regular with a step more than a quarter off the
    # template's (seed 27's far one), takes the template's step with its count; one
    # within a quarter of it (seed 1's) keeps its own
    template = own[0]["step_m"][1]
    for c in shared:
        if seed == 27:
            assert c["step_m"][1] == pytest.approx(template, rel=1e-9), c
        else:
            assert c["step_m"][1] != template and c["step_m"][1] == pytest.approx(template, rel=0.25), c


def test_no_regular_fan_no_shared_count():
    # seed 44: four dense fans of 25 (stays 3.9 m apart), every one read irregular
    # from the metre rows: each keeps its own reading (from the quarter-metre rows one
    # reads regular, 20, and the others take its count)
    d = rs.synth_training_sample(44, **SAMPLE)
    _, changes = rs.tree_set_cable_fans(
        d["tree_json"], d["cables"].ravel().tolist(), d["cables_base"], d["strip"].ravel().tolist(), d["obb"].tolist()
    )
    assert len(changes) == 4
    assert all(c["count_from"] == "anchors" for c in changes)
    assert all(c["fit"][0] > 0.15 or c["fit"][1] < 0.75 for c in changes)
    assert len({c["count"][1] for c in changes}) > 1


def test_a_dense_fans_stays_are_told_apart_in_the_fine_rows():
    # seed 2000016 (of the test split): two fans of 28 stays 2.06 m apart, the outer
    # ones crossing a metre row over about as much of the deck. From the quarter-metre
    # rows both read 28; from the metre rows one reads 33
    d = rs.synth_training_sample(2000016, **SAMPLE)
    truth = {p: n[2]["count"] for p, n in _fans(json.loads(d["tree_json"])["root"])}
    assert len(truth) == 2 and set(truth.values()) == {28}
    _, fine = _set_fans(d["tree_json"], d)
    assert sorted(c["path"] for c in fine) == sorted(truth)
    for c in fine:
        assert c["count"][1] == truth[c["path"]], c
        assert c["step_m"][1] == pytest.approx(2.06, abs=0.05), c
    _, rows = rs.tree_set_cable_fans(
        d["tree_json"], d["cables"].ravel().tolist(), d["cables_base"], d["strip"].ravel().tolist(), d["obb"].tolist()
    )
    assert sorted(c["count"][1] for c in rows) == [28, 33]


def test_no_cables_no_change_and_bad_input_is_named():
    d = rs.synth_training_sample(8, **SAMPLE)
    obb = d["obb"].tolist()
    strip = d["strip"].ravel().tolist()
    empty = [0.0] * d["cables"].size
    same, changes = rs.tree_set_cable_fans(d["tree_json"], empty, 0.0, strip, obb)
    assert changes == [] and json.loads(same) == json.loads(d["tree_json"])
    # a suspension bridge's hangers are not stays
    s = rs.synth_training_sample(0, **SAMPLE)
    same, changes = rs.tree_set_cable_fans(
        s["tree_json"], s["cables"].ravel().tolist(), s["cables_base"], [], s["obb"].tolist()
    )
    assert changes == [] and json.loads(same) == json.loads(s["tree_json"])
    with pytest.raises(rs.InvalidInputError, match="deck cables have 24 x 2048 cells, got 10"):
        rs.tree_set_cable_fans(d["tree_json"], [0.0] * 10, 0.0, strip, obb)
    with pytest.raises(rs.InvalidInputError, match="fine rows: expected none or 96 x 2048 cells, got 5"):
        rs.tree_set_cable_fans(d["tree_json"], empty, 0.0, strip, obb, cables_fine=[0.0] * 5)
    with pytest.raises(rs.InvalidInputError, match="obb: expected 7 numbers"):
        rs.tree_set_cable_fans(d["tree_json"], empty, 0.0, strip, obb[:3])
    with pytest.raises(rs.InvalidInputError, match="cables_base"):
        rs.tree_set_cable_fans(d["tree_json"], empty, float("nan"), strip, obb)
    with pytest.raises(rs.InvalidInputError, match="deck strip has 96 x 512 cells"):
        rs.tree_set_cable_fans(d["tree_json"], d["cables"].ravel().tolist(), d["cables_base"], [0.0] * 5, obb)
    assert np.isfinite(d["cables_base"])
