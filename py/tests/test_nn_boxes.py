"""Box-network targets and loss (paper §2.2.1) against roi's definitions."""

import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import bridgerecon_rs as rs
from bridgerecon.models import BridgeNet
from nn_helpers import tiny_config

from bridgerecon import boxes


def test_canonical_obb_is_the_same_box():
    rng = np.random.default_rng(1)
    for _ in range(20):
        b = np.concatenate(
            [
                rng.normal(0, 50, 2),
                [rng.uniform(-7, 7)],
                rng.uniform(5, 100, 2),
                [rng.normal(0, 10)],
                [rng.uniform(5, 50)],
            ]
        )
        c = boxes.canonical_obb(b)
        assert c[3] >= c[4] and -math.pi / 2 < c[2] <= math.pi / 2
        assert float(rs.obb_iou(b, c)) == pytest.approx(1.0, abs=1e-9)


def test_box_loss_without_clamp_is_roi_obb_loss():
    rng = np.random.default_rng(2)
    gt = rng.uniform(0.2, 1.0, (6, 5))
    pred = gt + rng.normal(0, 0.05, (6, 5))
    got = float(boxes.box_loss(torch.tensor(pred), torch.tensor(gt), 0.0))
    assert got == pytest.approx(float(np.mean(rs.obb_loss(pred, gt))), rel=1e-12)
    # the clamp only changes entries with |gt| < eps
    assert float(boxes.box_loss(torch.tensor(pred), torch.tensor(gt), 0.1)) == pytest.approx(got)


def test_box_sample_targets_decode_to_the_ground_truth():
    cfg = tiny_config()
    smp = boxes.make_box_sample(boxes.BOX_SEED_OFFSET + 3, cfg)
    s = cfg.model.bird_size
    assert smp["bird"].shape == (2, s, s) and smp["front"].shape == (2, s, s)
    assert 0.0 <= smp["bird"].min() and smp["bird"].max() <= 1.0
    _, bmap = boxes.bird_input(smp["points"], cfg)
    np.testing.assert_allclose(boxes.xy_decode(smp["xy"], bmap, s), smp["obb"][:5], rtol=1e-9)
    _, fmap = boxes.front_input(smp["points"], smp["obb"][:5], cfg)
    np.testing.assert_allclose(boxes.z_decode(smp["z"], fmap, s), smp["obb"][5:], rtol=1e-9)
    assert 0.0 < smp["xy"][0] < 1.0 and 0.0 < smp["xy"][1] < 1.0  # centre inside the view
    assert 0.0 < smp["z"][1] <= 1.0


def test_evaluate_boxes_reports_iou_and_classical():
    cfg = tiny_config()
    smp = boxes.make_box_sample(boxes.BOX_SEED_OFFSET + 4, cfg)
    m = boxes.evaluate_boxes(BridgeNet(cfg.model), cfg, samples=[smp])
    assert m["bridges"] == 1
    assert 0.0 <= m["box_iou_mean"] <= 1.0 and 0.0 <= m["classical_box_iou_mean"] <= 1.0
