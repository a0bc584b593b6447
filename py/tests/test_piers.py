"""tree_set_pier_rows / tree_set_abutment: a bridge's row of auxiliary piers and its
abutment read from the points under its deck, checked against the generator's true
trees the clouds were sampled from."""

import functools
import json

import bridgerecon_rs as br
import numpy as np
import pytest
from treewalk import leaf_paths

#: The first 40 training seeds hold 26 bridges with auxiliary piers.
SEEDS = range(40)


def similar_nodes(node, path="", out=None):
    out = [] if out is None else out
    if node[0] == "split":
        similar_nodes(node[1], path + "/0", out)
        similar_nodes(node[2], path + "/1", out)
    elif node[0] == "similar":
        out.append((path, node))
        similar_nodes(node[1], path + "/s", out)
    return out


def leaves(node, out=None):
    out = [] if out is None else out
    if node[0] == "split":
        leaves(node[1], out)
        leaves(node[2], out)
    elif node[0] == "similar":
        leaves(node[1], out)
    else:
        out.append(node[1])
    return out


def pier_row(doc):
    """The true tree's row of piers: the translate-1D over members of family 'pier'."""
    for path, n in similar_nodes(doc["root"]):
        fams = {leaf.get("family") for leaf in leaves(n[1])}
        if n[2]["type"] == "translate1d" and "pier" in fams:
            return path, n
    return None


@functools.cache
def sample(seed):
    # the views the evaluation's samples have: the simulated cloud is what they see
    return br.synth_training_sample(
        seed,
        size=64,
        views=(6, 6),
        points=(100, 100),
        deck_cables=True,
        deck_piers=True,
        probe_points=512,
        deck_strip=True,
    )


def read(d, doc, what=br.tree_set_pier_rows):
    return what(
        json.dumps(doc),
        d["piers"].ravel().tolist(),
        tuple(d["piers_band"]),
        d["cables"].ravel().tolist(),
        d["cables_base"],
        list(d["obb"]),
    )


def test_a_wrong_pier_count_is_read_again_from_the_cloud():
    right = tried = 0
    for seed in SEEDS:
        d = sample(seed)
        truth = json.loads(d["tree_json"])
        found = pier_row(truth)
        if found is None:
            continue
        path, node = found
        count, dz = node[2]["count"], d["obb"][6]
        first_m = next(lf for lf in leaves(node[1]) if lf.get("family") == "pier")["a"][0] * dz
        # the row given the wrong count, its piers moved 10 % out
        bad = json.loads(d["tree_json"])
        row = pier_row(bad)[1]
        row[2]["count"] = 1 if count > 1 else 2
        for leaf in leaves(row[1]):
            for end in ("a", "b"):
                leaf[end][0] *= 1.1
        fixed, changes = read(d, bad)
        tried += 1
        if not changes or changes[0]["count"] != [row[2]["count"], count]:
            continue
        right += 1
        (ch,) = changes
        assert ch["path"] == path
        assert abs(ch["first_m"][1] - first_m) < 2.0, (seed, ch, first_m)
        if count > 1:
            assert abs(ch["step_m"][1] - node[2]["distance"] * dz) < 2.0, (seed, ch)
        # the tree has the truth's components again
        assert br.tree_stats(fixed)["components"] == d["components"]
    assert tried == 26
    # measured: 23 of 26 (the misses read nothing or one pier of two)
    assert right >= 21, f"{right} of {tried}"


def test_an_abutment_decoded_short_of_the_deck_end_is_set_where_the_deck_ends():
    set_ = 0
    for seed in SEEDS:
        d = sample(seed)
        truth = json.loads(d["tree_json"])
        dz = d["obb"][6]
        path, true_block = next(
            (p, n) for p, n in leaf_paths(truth["root"]) if n[1].get("family") == "abutment"
        )
        t = true_block[1]
        faces = [(abs(t["a"][0]) + k * 0.5 * t["w"]) * dz for k in (-1, 1)]
        top = (t["b"][2] + 0.5) * dz
        # the block decoded 30 m short of the deck's end, lying down
        bad = json.loads(d["tree_json"])
        block = dict(leaf_paths(bad["root"]))[path][1]
        x = block["a"][0] - 30.0 / dz
        block["a"], block["b"] = [x - 0.02, 0.0, -0.3], [x + 0.02, 0.0, -0.3]
        block["w"], block["h"] = 0.2, 0.3
        fixed, ch = read(d, bad, br.tree_set_abutment)
        if ch is None:  # no column where the deck ends (an abutment buried in its bank)
            assert json.loads(fixed)["root"] == bad["root"]
            continue
        set_ += 1
        assert ch["path"] == path
        assert all(abs(a - b) < 4.0 for a, b in zip(ch["faces_m"][1], faces)), (seed, ch, faces)
        assert abs(ch["top_m"] - top) < 2.0, (seed, ch, top)
        got = dict(leaf_paths(json.loads(fixed)["root"]))[path][1]
        assert got["a"][2] == -0.5 and got["a"][:2] == got["b"][:2], got
    # measured: 17 of the 40 (every one set is right)
    assert set_ >= 15, set_


def test_an_abutment_is_set_under_the_deck_end_the_panels_placed():
    errors = {"inner": [], "outer": [], "half width": []}
    for seed in SEEDS:
        d = sample(seed)
        truth = json.loads(d["tree_json"])
        dz, half = d["obb"][6], 0.5 * d["obb"][3]
        path, true_block = next(
            (p, n) for p, n in leaf_paths(truth["root"]) if n[1].get("family") == "abutment"
        )
        t = true_block[1]
        faces = [(abs(t["a"][0]) + k * 0.5 * t["w"]) * dz for k in (-1, 1)]
        bad = json.loads(d["tree_json"])
        block = dict(leaf_paths(bad["root"]))[path][1]
        x = block["a"][0] - 30.0 / dz
        block["a"], block["b"] = [x - 0.02, 0.05, -0.3], [x + 0.02, 0.05, -0.3]
        block["w"], block["h"] = 0.1, 0.3
        strip = np.asarray(d["strip"], dtype=np.float32).ravel().tolist()
        cables = d["cables"].ravel().tolist()
        doc, panels = br.tree_set_deck_panels(
            json.dumps(bad), strip, list(d["obb"]), cables=cables, cables_base=d["cables_base"]
        )
        assert panels is not None, seed
        fixed, ch = br.tree_set_abutment(
            doc,
            d["piers"].ravel().tolist(),
            tuple(d["piers_band"]),
            cables,
            d["cables_base"],
            list(d["obb"]),
            half_deck_m=panels["half_deck_m"],
        )
        assert ch is not None and ch["path"] == path and ch["faces_from"] == "deck end", (seed, ch)
        lo, hi = ch["faces_m"][1]
        assert lo == pytest.approx(panels["half_deck_m"] - 1.0)
        assert hi == pytest.approx(min(half, lo + 7.0))
        errors["inner"].append(abs(lo - faces[0]))
        errors["outer"].append(abs(hi - faces[1]))
        got = dict(leaf_paths(json.loads(fixed)["root"]))[path][1]
        assert got["a"][2] == -0.5 and got["a"][:2] == got["b"][:2] and got["a"][1] == 0.0, got
        errors["half width"].append(abs(0.5 * (got["h"] - t["h"])) * dz)
    e = {k: np.array(v) for k, v in errors.items()}
    # measured (metres): the inner face a median 1.19 off, at most 2.78; the outer
    # where the box ends it on all 40; the half width a median 0.26 off, at most 0.60
    # (0 on the 17 box girders, whose abutments reach 1 m beyond their sides; a
    # truss's reaches 2 m beyond its planes' axes, 1 m less half a chord beyond its
    # chords' faces)
    assert np.median(e["inner"]) < 2.0 and e["inner"].max() < 4.0, e["inner"]
    assert (e["outer"] < 1e-6).sum() >= 36 and e["outer"].max() < 7.0, e["outer"]
    assert np.median(e["half width"]) < 0.5 and e["half width"].max() < 1.0, e["half width"]


def test_a_bridge_without_piers_or_a_tree_without_a_row_is_left_alone():
    for seed in SEEDS:
        d = sample(seed)
        truth = json.loads(d["tree_json"])
        if pier_row(truth) is None:
            break
    fixed, changes = read(d, truth)
    assert changes == []
    assert json.loads(fixed)["root"] == truth["root"]


def test_bad_input_is_refused_by_name():
    d = sample(4)
    doc = json.loads(d["tree_json"])
    piers, cables = d["piers"].ravel().tolist(), d["cables"].ravel().tolist()
    band, base, obb = tuple(d["piers_band"]), d["cables_base"], list(d["obb"])
    with pytest.raises(br.InvalidInputError, match="deck piers"):
        br.tree_set_pier_rows(json.dumps(doc), piers[:-1], band, cables, base, obb)
    with pytest.raises(br.InvalidInputError, match="deck cables"):
        br.tree_set_pier_rows(json.dumps(doc), piers, band, cables[:5], base, obb)
    with pytest.raises(br.InvalidInputError, match="piers_band"):
        br.tree_set_pier_rows(json.dumps(doc), piers, (np.nan, 0.0), cables, base, obb)
    with pytest.raises(br.InvalidInputError):
        br.tree_set_pier_rows(json.dumps(doc), piers, band, cables, base, obb[:6])
    with pytest.raises(br.InvalidInputError, match="deck piers"):
        br.tree_set_abutment(json.dumps(doc), piers[:-1], band, cables, base, obb)
    with pytest.raises(br.InvalidInputError, match="piers_band"):
        br.tree_set_abutment(json.dumps(doc), piers, (0.0, np.inf), cables, base, obb)
    for bad in (-5.0, 0.0, np.nan):
        with pytest.raises(br.InvalidInputError, match="deck's end"):
            br.tree_set_abutment(json.dumps(doc), piers, band, cables, base, obb, half_deck_m=bad)


def test_deck_piers_bin_the_points_under_the_deck_along_the_folded_half():
    # a box 200 m long, 40 m wide, 100 m high: local x in [-1, 1], y in [-0.2, 0.2]
    obb = [0.0, 0.0, 0.0, 200.0, 40.0, 50.0, 100.0]
    x = np.linspace(-1.0, 1.0, 801)
    deck = [(xi, y, z) for xi in x for y in (-0.1, 0.0, 0.1) for z in (-0.1, -0.05, 0.0)]
    ground = [(xi, y, -0.5) for xi in x for y in (-0.15, 0.0, 0.15)]
    column = [
        (sx * (0.5 + dx), 0.1, z)
        for sx in (1.0, -1.0)
        for dx in (-0.01, 0.0, 0.01)
        for z in np.linspace(-0.5, -0.15, 71)
    ]
    local = np.asarray(deck + ground + column, dtype=np.float32)
    cells, band = br.deck_piers(local, obb)
    assert cells.shape == (12, 2048) and cells.dtype == np.float32
    assert band[0] < -0.1 and band[1] > 0.0

    def at(xl):  # a column's index
        return int(abs(xl) * 2048)

    under, deck_rows = cells[:8], cells[8:]
    # the column, both halves folded onto one; the ground left out beside it
    assert under[:, at(0.5)].sum() > 0 and under[:, at(0.5) - 60 : at(0.5) - 30].sum() == 0
    assert deck_rows[:, at(0.25)].sum() > 0 and under[:, at(0.25)].sum() == 0
    with pytest.raises(br.InvalidInputError):
        br.deck_piers(local[:, :2], obb)


def parent_split(root, path):
    """The split at ``path``'s parent and which side ``path`` is (``1`` or ``2``)."""
    steps = [s for s in path.split("/") if s]
    node = root
    for s in steps[:-1]:
        node = node[1] if s == "s" else node[1 + int(s)]
    return node, 1 + int(steps[-1])


def test_a_row_missing_from_the_tree_is_put_in_and_one_too_many_taken_out():
    """The true tree less its row of piers gets it back from the cloud; a pierless
    bridge's tree given another's row has it taken out; true trees keep their
    structure."""
    put = taken = with_row = without = 0
    unit = None
    for seed in SEEDS:
        d = sample(seed)
        truth = json.loads(d["tree_json"])
        found = pier_row(truth)
        if found is not None:
            with_row += 1
            path, node = found
            unit = node
            # tree_pier_rows finds the true row by its geometry alone (no family labels)
            (found_row,) = [r for r in br.tree_pier_rows(d["tree_json"]) if r["path"] == path]
            assert found_row["count"] == node[2]["count"] and found_row["lowest_z"] < -0.45
            assert found_row["distance"] == node[2]["distance"]
            # the true tree keeps its structure: its row is given what the cloud shows
            _, changes = read(d, truth)
            assert [c["edit"] for c in changes] in ([], ["set"]), (seed, changes)
            # the row left out: the split before the abutment becomes the abutment
            bad = json.loads(d["tree_json"])
            split, side = parent_split(bad["root"], path)
            split[:] = split[3 - side]
            fixed, changes = read(d, bad)
            if changes and changes[0]["edit"] == "added":
                put += 1
                (ch,) = changes
                assert ch["path"] == path, (seed, ch)
                # where the reading is the truth's, the tree has the truth's structure
                # and components again
                if ch["count"][1] == node[2]["count"]:
                    cmp = br.tree_compare(fixed, d["tree_json"])
                    assert cmp["structure_match"], seed
                    assert br.tree_stats(fixed)["components"] == d["components"], seed
            else:
                assert changes == [] and json.loads(fixed)["root"] == bad["root"], (seed, changes)
    assert unit is not None
    for seed in SEEDS:
        d = sample(seed)
        truth = json.loads(d["tree_json"])
        if pier_row(truth) is not None:
            continue
        without += 1
        # a row of another bridge's piers put in before the abutment
        bad = json.loads(d["tree_json"])
        path = next(p for p, n in leaf_paths(bad["root"]) if n[1].get("family") == "abutment")
        split, side = parent_split(bad["root"], path)
        split[side] = ["split", json.loads(json.dumps(unit)), split[side]]
        fixed, changes = read(d, bad)
        if changes and changes[0]["edit"] == "removed":
            taken += 1
            assert changes[0]["path"] == path + "/0", (seed, changes)
            assert json.loads(fixed)["root"] == truth["root"], seed
        # the true tree itself keeps its structure
        fixed, changes = read(d, truth)
        assert changes == [] and json.loads(fixed)["root"] == truth["root"], (seed, changes)
    assert (with_row, without) == (26, 14)
    # measured: put in 22 of 26 (the others read no even row), taken out 8 of 14 (the
    # others show a fragment or a pier-like column past the tower, or too little deck)
    assert put >= 20 and taken >= 6, f"put in {put} of {with_row}, taken out {taken} of {without}"
