"""The deck's panel row set from its strip (tree_set_deck_panels, what recon and the
evaluation do after decoding), against the generator's own panel count."""

import json

import bridgerecon_rs as rs
import numpy as np
import pytest
from bridgerecon.data import node_at
from treewalk import SAMPLE, translations


# seed 1: a cable-stayed truss deck of 102 panels a side, 3: 25 panels; 0: a suspension
# box girder of 82 segments (the deck ending 42 m inside the box). The end's kind is the
# tree's: hangers along the deck say suspension, stays from a tower cable-stayed.
@pytest.mark.parametrize(
    ("seed", "end"), [(1, "cable_stayed"), (3, "cable_stayed"), (0, "suspension")]
)
def test_a_miscounted_panel_row_gets_the_generators_count_back(seed, end):
    d = rs.synth_training_sample(seed, **SAMPLE)
    truth = json.loads(d["tree_json"])
    strip = d["strip"].ravel().tolist()
    # the true tree with its panel row miscounted, as a decoder does
    doc = json.loads(d["tree_json"])
    _, info = rs.tree_set_deck_panels(doc, strip, d["obb"].tolist())
    assert info is not None
    row = node_at(doc["root"], info["path"])
    assert row[0] == "similar" and row[2]["type"] == "translate1d"
    assert row[2]["count"] == d["panels_per_half"]
    row[2]["count"] = d["panels_per_half"] + 7

    out, info = rs.tree_set_deck_panels(doc, strip, d["obb"].tolist())
    assert info["count"] == [d["panels_per_half"] + 7, d["panels_per_half"]]
    true_step = node_at(truth["root"], info["path"])[2]["distance"]
    assert info["distance"][1] == pytest.approx(true_step, rel=5e-3)
    assert info["period_m"] == pytest.approx(true_step * truth["obb"]["dz"], rel=5e-3)
    assert info["end"] == end
    # the whole model: every component back, each member within 1 % of the box
    # height of its true place
    cmp = rs.tree_compare(out, d["tree_json"])
    assert cmp["pred_components"] == d["components"]
    assert cmp["structure_match"]
    assert rs.tree_stats(out)["components"] == d["components"]
    got = {(c["path"], tuple(c["copy"])): c for c in rs.tree_assemble(out, merge_tolerance=0)}
    want = rs.tree_assemble(d["tree_json"], merge_tolerance=0)
    assert len(got) == len(want)
    worst = 0.0
    for c in want:
        g = got[(c["path"], tuple(c["copy"]))]
        if c["kind"] != "irregular":
            worst = max(worst, float(np.abs(g["local_vec"][:6] - c["local_vec"][:6]).max()))
    assert worst < 0.01


# seeds 4 and 64: box girders whose strip's spectrum reads one segment off (9 for 10,
# 10 for 9); 7: one where the spectrum shows no period. A girder's segments show at
# their joints only, and a row whose member is a single cuboid is read there.
@pytest.mark.parametrize("seed", [4, 7, 64])
def test_a_box_girders_segments_are_counted_by_their_joints(seed):
    d = rs.synth_training_sample(seed, **SAMPLE)
    strip, obb = d["strip"].ravel().tolist(), d["obb"].tolist()
    truth = json.loads(d["tree_json"])
    n = d["panels_per_half"]
    doc = json.loads(d["tree_json"])
    _, info = rs.tree_set_deck_panels(doc, strip, obb)
    assert info["period_from"] == "joints"
    assert info["count"] == [n, n]
    row = node_at(truth["root"], info["path"])
    assert row[1][0] == "shape" and row[1][1]["type"] == "cuboid"
    assert info["period_m"] == pytest.approx(row[2]["distance"] * truth["obb"]["dz"], rel=5e-3)
    # the same strip under a row whose member is a subtree (as a truss panel is):
    # the spectrum's reading, off
    node_at(doc["root"], info["path"])[1] = ["split", row[1], row[1]]
    _, other = rs.tree_set_deck_panels(doc, strip, obb)
    assert other is None or (other["period_from"] == "spectrum" and other["count"][1] != n)


def test_no_panels_or_no_row_leaves_the_tree_and_bad_input_is_named():
    d = rs.synth_training_sample(3, **SAMPLE)
    obb = d["obb"].tolist()
    n = d["strip"].size
    # an empty strip shows no panels
    same, info = rs.tree_set_deck_panels(d["tree_json"], [0.0] * n, obb)
    assert info is None
    assert json.loads(same) == json.loads(d["tree_json"])
    # a tree without a row along the bridge
    tower = {
        "format": "bridgerecon-tree",
        "version": 1,
        "root": ["shape", {"type": "cylinder", "a": [0, 0, -0.5], "b": [0, 0, 0.5], "r": 0.1}],
    }
    same, info = rs.tree_set_deck_panels(tower, d["strip"].ravel().tolist(), obb)
    assert info is None and json.loads(same)["root"] == tower["root"]
    with pytest.raises(rs.InvalidInputError, match="deck strip has 96 x 512 cells, got 10"):
        rs.tree_set_deck_panels(d["tree_json"], [0.0] * 10, obb)
    with pytest.raises(rs.InvalidInputError, match="obb: expected 7 numbers, got 3"):
        rs.tree_set_deck_panels(d["tree_json"], d["strip"].ravel().tolist(), [1.0, 2.0, 3.0])


# seeds 0 and 3: clouds that cover the deck to its end, where the last panel seen is
# the deck's last (samples whose cloud misses the ends need the box: end="box")
@pytest.mark.parametrize("seed", [0, 3])
def test_the_last_panel_seen_ends_a_covered_deck(seed):
    d = rs.synth_training_sample(seed, **SAMPLE)
    _, info = rs.tree_set_deck_panels(
        d["tree_json"], d["strip"].ravel().tolist(), d["obb"].tolist(), end="strip"
    )
    assert info["end"] == "seen"
    assert info["count"] == [d["panels_per_half"], d["panels_per_half"]]
    assert info["half_deck_m"] == pytest.approx(info["count"][1] * info["period_m"])
    with pytest.raises(rs.InvalidInputError, match='end: expected "box" or "strip"'):
        rs.tree_set_deck_panels(d["tree_json"], d["strip"].ravel().tolist(), d["obb"].tolist(), end="x")


def _fans(root):
    """Every translate-2D of a tree (its path and parameters), in pre-order."""
    return [(p, n[2]) for p, n in translations(root, "translate2d")]


# seed 0: a suspension box girder (82 segments a side, hangers at every panel node of
# the main span); seed 19: a suspension truss
@pytest.mark.parametrize("seed", [0, 19])
def test_miscounted_hangers_hang_from_every_panel_node_again(seed):
    d = rs.synth_training_sample(seed, **SAMPLE)
    truth = json.loads(d["tree_json"])
    rows = _fans(truth["root"])
    assert len(rows) == 2, "the hanger and main-cable segment rows"
    # the hanger and segment rows miscounted and too long a step, as a decoder does
    # (their sag with the square of the step: the same parabola)
    doc = json.loads(d["tree_json"])
    for path, _ in rows:
        p = node_at(doc["root"], path)[2] if path != "/" else doc["root"][2]
        p["count"] += 6
        p["d1"] *= 1.3
        p["d2"] *= 1.3
        p["sag"] = [s * 1.69 for s in p["sag"]]
    out, info = rs.tree_set_deck_panels(doc, d["strip"].ravel().tolist(), d["obb"].tolist())
    assert info["count"][0] == info["count"][1] == d["panels_per_half"]
    hung = {h["path"]: h for h in info["hangers"]}
    assert sorted(hung) == sorted(p for p, _ in rows)
    for path, p in rows:
        assert hung[path]["count"] == [p["count"] + 6, p["count"]]
        # the tower where the generator put it (the decoded one here is the true one:
        # "tree" where this sample's strip does not show it crossing)
        assert hung[path]["tower_from"] in ("strip", "tree")
        span = json.loads(d["params_json"])["main_span"]
        assert hung[path]["tower_m"] == pytest.approx(0.5 * span, abs=3.0)
    # every component back, each member within 1 % of the box height of its place
    cmp = rs.tree_compare(out, d["tree_json"])
    assert cmp["structure_match"] and cmp["pred_components"] == d["components"]
    got = {(c["path"], tuple(c["copy"])): c for c in rs.tree_assemble(out, merge_tolerance=0)}
    want = rs.tree_assemble(d["tree_json"], merge_tolerance=0)
    worst = max(
        float(np.abs(got[(c["path"], tuple(c["copy"]))]["local_vec"][:6] - c["local_vec"][:6]).max())
        for c in want
        if c["kind"] != "irregular"
    )
    assert worst < 0.01


@pytest.mark.parametrize("seed", [0, 19])
def test_hanger_rows_decoded_a_panel_out_still_count_from_the_first_node(seed):
    # the rows' originals decoded 0.7 of a panel farther out (their reach 1.7 panels:
    # counted from the node nearest it, the rows came back a copy short)
    d = rs.synth_training_sample(seed, **SAMPLE)
    truth = json.loads(d["tree_json"])
    rows = _fans(truth["root"])
    doc = json.loads(d["tree_json"])
    for path, p in rows:
        leaf = node_at(doc["root"], path)[1][1]
        dx = 0.7 * min(p["d1"], p["d2"])
        leaf["a"][0] += dx
        leaf["b"][0] += dx
        node_at(doc["root"], path)[2]["count"] += 3
    _, info = rs.tree_set_deck_panels(doc, d["strip"].ravel().tolist(), d["obb"].tolist())
    hung = {h["path"]: h for h in info["hangers"]}
    assert sorted(hung) == sorted(p for p, _ in rows)
    for path, p in rows:
        assert hung[path]["count"] == [p["count"] + 3, p["count"]]


def _move_towers(node, factor):
    """Every irregular leaf (a tower) off the middle moved to ``factor`` of its x."""
    if node[0] == "shape":
        s = node[1]
        c = 0.5 * (s["min"][0] + s["max"][0]) if s["type"] == "irregular" else 0.0
        if c > 0:
            s["min"][0] += (factor - 1) * c
            s["max"][0] += (factor - 1) * c
        return
    for ch in node[1:]:
        if isinstance(ch, list):
            _move_towers(ch, factor)


@pytest.mark.parametrize("seed", [0, 19])
def test_hangers_end_before_the_tower_standing_above_the_deck(seed):
    # the towers decoded at 80 % of their place, out of the strip's search: the rows
    # end before the decoded tower (too short) without the points above the deck,
    # before the tower standing through them with
    d = rs.synth_training_sample(seed, **SAMPLE, deck_cables=True)
    span = json.loads(d["params_json"])["main_span"]
    rows = _fans(json.loads(d["tree_json"])["root"])
    doc = json.loads(d["tree_json"])
    _move_towers(doc["root"], 0.8)
    strip = d["strip"].ravel().tolist()
    _, alone = rs.tree_set_deck_panels(doc, strip, d["obb"].tolist())
    cables = np.asarray(d["cables"], dtype=np.float32).ravel().tolist()
    _, seen = rs.tree_set_deck_panels(doc, strip, d["obb"].tolist(), cables=cables, cables_base=d["cables_base"])
    for path, p in rows:
        a = next(h for h in alone["hangers"] if h["path"] == path)
        b = next(h for h in seen["hangers"] if h["path"] == path)
        assert a["tower_from"] == "tree" and a["count"][1] < p["count"]
        assert b["tower_from"] == "cables" and b["count"][1] == p["count"]
        assert b["tower_m"] == pytest.approx(0.5 * span, abs=3.0)
    with pytest.raises(rs.InvalidInputError, match="cables_base"):
        rs.tree_set_deck_panels(doc, strip, d["obb"].tolist(), cables=cables, cables_base=float("nan"))
