"""Box-network targets and loss (paper §2.2.1) against roi's definitions."""

import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import bridgerecon_rs as rs
from bridgerecon import boxes
from bridgerecon.models import BridgeNet
from nn_helpers import tiny_config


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


def _thin_box_cloud(rng, rz, centre=(100.0, -50.0), size=(400.0, 40.0)):
    u = rng.uniform(-0.5, 0.5, (20000, 2)) * size
    c, s = math.cos(rz), math.sin(rz)
    xy = np.stack([c * u[:, 0] - s * u[:, 1], s * u[:, 0] + c * u[:, 1]], 1) + centre
    return np.concatenate([xy, rng.uniform(0, 30, (len(xy), 1))], 1)


def test_bird_symmetries_move_view_and_target_together():
    """Each of the 8 symmetries of the square moves the bird view's density centroid and
    principal axis where bird_target_transform moves tx, ty and the doubled angle, and
    models._bird_inverse undoes it."""
    from bridgerecon.models import DIHEDRAL, _bird_inverse, bird_transform

    cfg = tiny_config()
    cfg.model.bird_size = 64
    rng = np.random.default_rng(3)
    cc = (np.arange(64) + 0.5) / 64
    X, Y = np.meshgrid(cc, cc)  # columns: x fraction; rows: y fraction downwards
    for rz in (-1.3, -0.2, 0.6, 1.5):
        pts = _thin_box_cloud(rng, rz)
        img, bmap = boxes.bird_input(pts, cfg)
        obb = boxes.canonical_obb([100, -50, rz, 400, 40, 15, 30])
        t = boxes.bird_raw_target(torch.tensor(boxes.xy_target(obb, bmap, 64))[None])
        for g in DIHEDRAL:
            im = bird_transform(torch.from_numpy(img)[None], *g)[0, 0].numpy().astype(float)
            tt = boxes.bird_target_transform(t, *g)
            w = im / im.sum()
            mx, my = (w * X).sum(), (w * Y).sum()
            cxx, cyy = (w * (X - mx) ** 2).sum(), (w * (Y - my) ** 2).sum()
            cxy = (w * (X - mx) * (Y - my)).sum()
            rz_view = -0.5 * math.atan2(2 * cxy, cxx - cyy)  # y down in the view
            rz_t = 0.5 * math.atan2(float(tt[0, 3]), float(tt[0, 2]))
            d = (rz_view - rz_t + math.pi / 2) % math.pi - math.pi / 2
            assert abs(mx - float(tt[0, 0])) < 0.01 and abs(my - float(tt[0, 1])) < 0.01
            assert abs(d) < 0.02, (g, rz_view, rz_t)
            torch.testing.assert_close(_bird_inverse(tt, *g), t)


def test_bird_net_outputs_the_contract_and_wraps_the_angle():
    """obb_bird decodes (cos 2rz, sin 2rz) to rz in (−π/2, π/2] and log extents to
    positive extents; boxes just either side of ±π/2 have near-equal raw targets."""
    from bridgerecon.models import BirdBoxNet

    r = torch.tensor([[0.5, 0.4, math.cos(2 * 1.5), math.sin(2 * 1.5), math.log(0.6), -3.0]])
    v = BirdBoxNet.decode(r)
    assert v.shape == (1, 5)
    torch.testing.assert_close(v[0, 2], torch.tensor(1.5))
    assert v[0, 3] == pytest.approx(0.6) and v[0, 4] == pytest.approx(math.exp(-3.0))
    a = boxes.bird_raw_target(torch.tensor([[0.5, 0.5, math.pi / 2 - 1e-3, 0.5, 0.02]]))
    b = boxes.bird_raw_target(torch.tensor([[0.5, 0.5, -math.pi / 2 + 1e-3, 0.5, 0.02]]))
    assert float((a - b).abs().max()) < 1e-2
    cfg = tiny_config()
    net = BridgeNet(cfg.model).eval()
    out = net.obb_bird(torch.rand(3, 2, 16, 16))
    assert out.shape == (3, 5) and bool((out[:, 3:] > 0).all())
    assert bool((out[:, 2].abs() <= math.pi / 2 + 1e-6).all())
    assert net.obb_front(torch.rand(3, 2, 16, 16)).shape == (3, 2)


def test_fit_losses_are_zero_at_the_target_and_finite_at_zero_yaw():
    xy = torch.tensor([[0.5, 0.5, 0.0, 0.5, 0.02], [0.4, 0.6, -1.2, 0.55, 0.03]])
    t = boxes.bird_raw_target(xy)
    raw = torch.cat([t[:, :4], t[:, 4:].log()], 1)
    assert float(boxes.bird_fit_loss(raw, t)) == pytest.approx(0.0, abs=1e-6)
    # a shift across the box by 10 % of its width costs 0.1, along it 10 % of dx too
    across = raw.clone()
    across[0, 1] += 0.1 * 0.02  # rz = 0: across the box is the view's y
    assert float(boxes.bird_fit_loss(across[:1], t[:1])) == pytest.approx(0.1, rel=1e-4)
    along = raw.clone()
    along[0, 0] += 0.1 * 0.5
    assert float(boxes.bird_fit_loss(along[:1], t[:1])) == pytest.approx(0.1, rel=1e-4)
    z = torch.tensor([[0.45, 0.15]])
    assert float(boxes.front_fit_loss(torch.tensor([[0.45, math.log(0.15)]]), z)) < 1e-6
