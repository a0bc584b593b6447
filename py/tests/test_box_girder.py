"""A box girder's segment set to the deck the cloud shows (tree_set_deck_panels with
the deck's band, recon's set_box_girder), against the generator's own girder."""

import json

import bridgerecon_rs as rs
import numpy as np
import pytest
from bridgerecon.data import node_at
from treewalk import SAMPLE


def _set(d, doc, band):
    return rs.tree_set_deck_panels(
        doc, d["strip"].ravel().tolist(), d["obb"].tolist(), band=band
    )


# seeds 5, 20: cable-stayed bridges on box girders (274 and 206 m high boxes: height
# cells of 1.07 and 0.80 m)
@pytest.mark.parametrize("seed", [5, 20])
def test_a_decoded_girder_segment_gets_the_decks_section_back(seed):
    d = rs.synth_training_sample(seed, **SAMPLE, deck_piers=True)
    assert json.loads(d["params_json"])["family"] == "cable_stayed_box"
    dz, band = d["obb"][6], tuple(d["piers_band"])
    truth, ch = _set(d, d["tree_json"], band)
    path = ch["path"]
    true_row = node_at(json.loads(d["tree_json"])["root"], path)
    seg = true_row[1][1]
    assert true_row[1][0] == "shape" and seg["type"] == "cuboid"
    step = true_row[2]["distance"]
    # as a decoder gives it: 2.4 times as deep, 8 m too wide, 3 m off across, tilted
    # 2 m, 0.7 steps long, starting 0.4 m off
    doc = json.loads(d["tree_json"])
    mine = node_at(doc["root"], path)[1][1]
    sgn = np.sign(seg["b"][0] - seg["a"][0])
    x0 = seg["a"][0] + sgn * 0.4 / dz
    mine["a"] = [x0, seg["a"][1] + 3.0 / dz, seg["a"][2] + 1.0 / dz]
    mine["b"] = [x0 + sgn * 0.7 * step, seg["b"][1] + 3.0 / dz, seg["b"][2] - 1.0 / dz]
    mine["h"] = seg["h"] * 2.4
    mine["w"] = seg["w"] + 8.0 / dz
    out, ch = _set(d, json.dumps(doc), band)
    g = ch["segment"]
    step = ch["distance"][1]  # the panel length the strip shows
    assert g["path"] == path + "/s"
    assert g["depth_m"][0] == pytest.approx(2.4 * seg["h"] * dz)
    got = node_at(json.loads(out)["root"], path)[1][1]
    # one (read) step long from where it started, level, centred across and up on the
    # truth
    assert got["a"][0] == pytest.approx(x0) and abs(got["b"][0] - got["a"][0]) == pytest.approx(step)
    assert got["a"][1:] == got["b"][1:]
    assert g["length_m"][1] == pytest.approx(step * dz)
    cell = dz / 256
    assert abs(got["a"][2] - seg["a"][2]) * dz < 0.5 * cell + 0.2
    assert abs(got["h"] - seg["h"]) * dz < 1.2 * cell
    assert abs(got["w"] - seg["w"]) * dz < 1.5
    assert abs(got["a"][1] - seg["a"][1]) * dz < 1.0
    # the true girder is left about where it is
    t = node_at(json.loads(truth)["root"], path)[1][1]
    assert abs(t["h"] - seg["h"]) * dz < 1.2 * cell and abs(t["a"][2] - seg["a"][2]) * dz < 0.5 * cell + 0.2


def test_a_band_missing_the_girders_underside_keeps_its_top_and_the_least_depth():
    # seed 11: the band's bottom 0.6 m above the girder's (the underside is seen by
    # few points), its core 2 m thinner than the girder's 3.8 m
    d = rs.synth_training_sample(11, **SAMPLE, deck_piers=True)
    dz, band = d["obb"][6], tuple(d["piers_band"])
    truth = json.loads(d["tree_json"])
    _, ch = _set(d, d["tree_json"], band)
    seg = node_at(truth["root"], ch["path"])[1][1]
    g = ch["segment"]
    top = g["z_m"][1] + 0.5 * g["depth_m"][1]
    assert g["depth_m"][1] == pytest.approx(2.0)
    assert abs(top - (seg["a"][2] + 0.5 + 0.5 * seg["h"]) * dz) < 0.5


def test_a_truss_panel_and_no_band_leave_the_segment_alone_and_bad_bands_are_named():
    # seed 12: a cable-stayed truss: the panel row's member is a subtree
    d = rs.synth_training_sample(12, **SAMPLE, deck_piers=True)
    assert json.loads(d["params_json"])["family"] == "cable_stayed_truss"
    _, ch = _set(d, d["tree_json"], tuple(d["piers_band"]))
    assert ch["segment"] is None
    d = rs.synth_training_sample(5, **SAMPLE, deck_piers=True)
    _, ch = _set(d, d["tree_json"], None)
    assert ch["segment"] is None
    for bad in [(0.1, -0.1), (float("nan"), 0.1)]:
        with pytest.raises(rs.InvalidInputError, match="band"):
            _set(d, d["tree_json"], bad)
