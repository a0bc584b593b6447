"""A cable-stayed bridge's stays laid in the plane across the bridge that the cloud
shows along them (tree_set_fan_planes), and its towers placed along the bridge where
its fans read them (tree_set_tower_places): what recon and the evaluation do after
the fans, against the generator's own bridges."""

import json

import bridgerecon_rs as rs
import numpy as np
import pytest
from treewalk import SAMPLE, leaf_paths, translations

# the evaluation's cloud of a sample: 24 000 points, bridge-local
CLOUD = {**SAMPLE, "deck_cables": True, "points": (24000, 24000)}


def cable_stayed(seeds, **opts):
    for seed in seeds:
        d = rs.synth_training_sample(seed, **opts)
        if json.loads(d["params_json"])["family"].startswith("cable_stayed"):
            yield seed, d


def test_stays_decoded_off_their_plane_are_laid_back_in_it():
    errors, fans, read = [], 0, 0
    for seed, d in cable_stayed(range(60), **CLOUD):
        doc = json.loads(d["tree_json"])
        dz = d["obb"][6]
        true = {}
        for path, node in translations(doc["root"], "translate2d"):
            stay = node[1][1]
            true[path] = (stay["b"][1] * dz, stay["a"][1] * dz)
            # decoded 3 m out at the deck and 4 m across at the tower
            stay["b"][1] += (-3.0 if stay["b"][1] < 0 else 3.0) / dz
            stay["a"][1] += 4.0 / dz
        fans += len(true)
        out, changes = rs.tree_set_fan_planes(
            json.dumps(doc), d["points"], d["cables_base"], list(d["obb"])
        )
        laid = dict(translations(json.loads(out)["root"], "translate2d"))
        for c in changes:
            read += 1
            deck, tower = true[c["path"]]
            assert c["plane"] == ("middle" if abs(deck) < 1e-9 else "sides"), (seed, c)
            errors += [c["deck_y_m"][1] - deck, c["tower_y_m"][1] - tower]
            # the tree holds what the change says
            stay = laid[c["path"]][1][1]
            assert stay["b"][1] * dz == pytest.approx(c["deck_y_m"][1], abs=1e-6)
            assert stay["a"][1] * dz == pytest.approx(c["tower_y_m"][1], abs=1e-6)
    # measured: 53 of the 54 fans of the 36 cable-stayed bridges of seeds 0-59 read
    # (the one not: seed 4's, whose cloud holds few points along its stays), every
    # deck and tower anchor within 0.39 m of the generator's
    assert read >= 0.9 * fans, (read, fans)
    assert max(abs(e) for e in errors) < 0.5, errors


def test_towers_decoded_along_the_bridge_stand_where_the_fans_read_them():
    errors, towers = [], 0
    for seed, d in cable_stayed(range(40), **SAMPLE, deck_cables=True):
        dz = d["obb"][6]

        def fans(doc, d=d):
            return rs.tree_set_cable_fans(
                doc,
                d["cables"].ravel().tolist(),
                d["cables_base"],
                d["strip"].ravel().tolist(),
                d["obb"].tolist(),
                cables_fine=d["cables_fine"].ravel().tolist(),
            )

        # the true towers' extents: placing them reports where they were
        _, truth = rs.tree_set_tower_places(d["tree_json"], fans(d["tree_json"])[1], d["obb"].tolist())
        true = {c["path"]: c["x_m"][0] for c in truth}
        # decoded 20 m outwards (2 m for the middle's, which still stands across it)
        bad = json.loads(d["tree_json"])
        for path, node in leaf_paths(bad["root"]):
            leaf = node[1]
            if leaf["type"] == "irregular" and path in true:
                shift = 2.0 if true[path][0] < 0 < true[path][1] else 20.0
                leaf["placement"]["translation"][0] += shift / dz
        doc, read = fans(json.dumps(bad))
        _, placed = rs.tree_set_tower_places(doc, read, d["obb"].tolist())
        towers += len(true)
        for c in placed:
            assert c["x_m"][0] != pytest.approx(true[c["path"]], abs=1.0), (seed, c)
            errors += [a - b for a, b in zip(c["x_m"][1], true[c["path"]])]
    errors = np.abs(errors)
    # measured on the 24 cable-stayed bridges of seeds 0-39 (the 24 towers their fans
    # read, all placed again): the faces a median 0.25 m from the generator's, 43 of 48
    # within 1 m; a tower whose far side the cables do not show reads narrow (seed 27's
    # outer face 6.3 m in, seed 5's inner 4.4 m)
    assert len(errors) >= 0.9 * 2 * towers, (len(errors), towers)
    assert np.median(errors) < 0.5 and (errors < 1.0).mean() >= 0.8, errors
    assert errors.max() < 7.0, errors


def test_bad_input_is_named():
    d = rs.synth_training_sample(5, **SAMPLE, deck_cables=True)
    obb = list(d["obb"])
    pts = np.array(d["points"], dtype=np.float64)
    pts[3, 1] = np.nan
    with pytest.raises(rs.InvalidInputError, match="points"):
        rs.tree_set_fan_planes(d["tree_json"], pts, d["cables_base"], obb)
    with pytest.raises(rs.InvalidInputError, match="cables_base"):
        rs.tree_set_fan_planes(d["tree_json"], d["points"], float("nan"), obb)
    with pytest.raises(rs.InvalidInputError, match=r"cable_fans\[0\]"):
        rs.tree_set_tower_places(d["tree_json"], [{"path": "/0"}], obb)
    with pytest.raises(rs.InvalidInputError, match=r"tower_faces_m"):
        rs.tree_set_tower_places(d["tree_json"], [{"path": "/0", "tower_faces_m": "x"}], obb)
    # a fan that read no tower places none
    out, placed = rs.tree_set_tower_places(d["tree_json"], [{"path": "/0", "tower_faces_m": None}], obb)
    assert placed == [] and json.loads(out)["root"] == json.loads(d["tree_json"])["root"]
