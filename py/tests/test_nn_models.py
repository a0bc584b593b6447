"""Model shapes, shipped configs, the OBB loss and cuboid corners against bridgerecon_rs."""

from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import bridgerecon_rs as rs
from bridgerecon.config import config_from_dict, load_config
from bridgerecon.losses import cuboid_corners, obb_relative_loss, shape_corners
from bridgerecon.models import BridgeNet, MultiViewCNN, PointNet
from nn_helpers import tiny_config

CONFIGS = sorted((Path(__file__).parent.parent / "configs").glob("*.toml"))


def test_every_shipped_config_loads():
    assert {p.stem for p in CONFIGS} >= {"cpu", "paper"}
    for p in CONFIGS:
        cfg = load_config(p)
        assert cfg.name == p.stem
        assert cfg.model.code_dim == 128
        # the paper's (λcls, λshape, λsim); the cpu configs raise λcls (see cpu.toml),
        # the fine-tunes of every tree network together with the root-reading
        # classifier (runs/cpu16, cpu17: shipped) further
        raised = {"cpu-root-norm-all-ft": 20.0, "cpu-root-norm-all-ft2": 20.0,
                  "cpu-root-norm-all-ft3": 40.0, "cpu-root-norm-all-ft4": 20.0}
        want_cls = raised.get(p.stem, 10.0 if p.stem.startswith("cpu") else 1.0)
        assert (cfg.loss.cls, cfg.loss.shape, cfg.loss.sim) == (want_cls, 20.0, 5.0)


def test_the_fine_tune_config_takes_every_tensor_of_its_start():
    """cpu-probes-ft fine-tunes cpu-probes' weights (train --init): the same model and
    data, so --init loads every tensor and the data cache is shared; only the loss
    weights of the similar head's directions and the schedule differ."""
    by = {p.stem: load_config(p) for p in CONFIGS}
    ft, base = by["cpu-probes-ft"], by["cpu-probes"]
    assert ft.to_dict()["model"] == base.to_dict()["model"]
    assert ft.to_dict()["data"] == base.to_dict()["data"]
    assert (ft.loss.reflect, ft.loss.direction) == (5.0, 5.0)
    assert (base.loss.reflect, base.loss.direction, base.loss.count_relative) == (1.0, 1.0, 0.0)
    assert ft.train.lr < base.train.lr


def test_the_strip_and_count_configs_start_from_the_shipped_chain():
    """cpu-strip-ft adds the deck strip to cpu-probes-ft's model and cpu-counts-ft the
    copy counts to that (or to cpu-probes-ft at once): a warm start (train --init) takes
    every tensor of its start,
    the grown layers widened, and only the new strip network starts fresh; the data
    (and so the data cache) stays the same along the chain."""
    from bridgerecon.models import BridgeNet
    from bridgerecon.train import warm_start_tensors

    by = {p.stem: load_config(p) for p in CONFIGS}
    chain = [by["cpu-probes-ft"], by["cpu-strip-ft"], by["cpu-counts-ft"]]
    nets = [BridgeNet(c.model).state_dict() for c in chain]
    same, grown = warm_start_tensors(nets[1], nets[0])
    assert grown == ["encoder.attributes.0.weight"]
    assert {k for k in nets[1] if k not in same} == {
        k for k in nets[1] if k.startswith("encoder.strip.")
    }
    same, grown = warm_start_tensors(nets[2], nets[1])
    assert set(same) == set(nets[2])
    assert sorted(grown) == [
        "encoder.attributes.2.bias", "encoder.attributes.2.weight", "encoder.fusion.0.weight"
    ]
    # or in one step from the shipped model (train --init models/default)
    same, grown = warm_start_tensors(nets[2], nets[0])
    assert sorted(grown) == [
        "encoder.attributes.0.weight",
        "encoder.attributes.2.bias",
        "encoder.attributes.2.weight",
        "encoder.fusion.0.weight",
    ]
    assert {k for k in nets[2] if k not in same} == {
        k for k in nets[2] if k.startswith("encoder.strip.")
    }
    assert chain[1].to_dict()["data"] == chain[2].to_dict()["data"] == chain[0].to_dict()["data"]
    assert (chain[1].model.deck_strip, chain[2].model.attribute_counts) == (1, 1)


def test_paper_config_has_the_paper_sizes():
    cfg = load_config(next(p for p in CONFIGS if p.stem == "paper"))
    m = cfg.model
    assert m.view_size == 1024 and m.point_widths == [64, 256, 1024, 4096]
    # the paper's 4 x 4 x 1024 feature after view pooling: a 16384-wide FC input
    assert MultiViewCNN(m.view_size, m.mv_channels, [], 0.0).flat == 16384
    assert m.mv_fc == [10321, 6502, 4096] and m.fusion_hidden == 1024
    assert cfg.train.lr == 1e-3 and cfg.train.lr_final == 1e-6 and cfg.train.epochs == 500


def test_config_errors_name_the_key():
    with pytest.raises(ValueError, match="model.view_sise"):
        config_from_dict({"model": {"view_sise": 3}}, "x.toml")
    with pytest.raises(ValueError, match=r"\[modle\]"):
        config_from_dict({"modle": {}}, "x.toml")


def test_every_network_shape():
    cfg = tiny_config()
    m = cfg.model
    net = BridgeNet(m).eval()
    with torch.no_grad():
        for v, p in ((2, 64), (5, 17), (1, 1)):
            code = net.encoder(torch.rand(3, v, 2, 16, 16), torch.rand(3, p, 3))
            assert code.shape == (3, 128)
        assert net.obb_bird(torch.rand(2, 2, 16, 16)).shape == (2, 5)
        assert net.obb_front(torch.rand(2, 2, 16, 16)).shape == (2, 2)
        c = torch.randn(7, 128)
        assert net.node_cls(c).shape == (7, 3)
        left, right = net.split(c)
        assert left.shape == right.shape == (7, 128)
        child, params = net.similar(c)
        assert child.shape == (7, 128) and params.shape == (7, 16)
        assert net.shape_cls(c).shape == (7, 3)
        assert net.cuboid(c).shape == (7, 8)
        assert net.cylinder(c).shape == (7, 7)
        box, occ = net.irregular(c)
        assert box.shape == (7, 6) and occ.shape == (7, 8, 8, 8)
        assert float(occ.min()) > 0 and float(occ.max()) < 1


def test_point_net_is_order_invariant():
    pn = PointNet([8, 16], 0.0).eval()
    x = torch.rand(2, 30, 3)
    with torch.no_grad():
        assert torch.allclose(pn(x), pn(x[:, torch.randperm(30)]))


def test_obb_loss_matches_roi():
    rng = np.random.default_rng(0)
    gt = rng.uniform(0.5, 2.0, (5, 7))
    pred = gt + rng.normal(0, 0.1, (5, 7))
    ref = np.mean(rs.obb_loss(pred, gt))
    got = float(obb_relative_loss(torch.tensor(pred), torch.tensor(gt)))
    assert got == pytest.approx(ref, rel=1e-12)


def _mesh_corners(shape):
    """The 8 distinct vertices of export's mesh of one shape (independent reference)."""
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        rs.export_tree(["shape", shape], [0, 0, 0, 1, 1, 0, 1], ply=f"{d}/m.ply")
        v, _ = rs.read_mesh(f"{d}/m.ply")
    return np.unique(np.round(v, 9), axis=0)


@pytest.mark.parametrize(
    "a,b",
    [
        ([0, 0, 0], [1, 0.2, 0.1]),
        ([0.3, 0.1, -0.2], [0.3, 0.1, 0.5]),
        ([0, 0, 0], [-0.2, 0.7, -0.3]),
    ],
)
def test_cuboid_corners_match_export(a, b):
    w, h = 0.05, 0.12
    ref = _mesh_corners({"type": "cuboid", "a": a, "b": b, "w": w, "h": h})
    assert len(ref) == 8
    got = cuboid_corners(
        torch.tensor([a], dtype=torch.float64),
        torch.tensor([b], dtype=torch.float64),
        torch.tensor([w], dtype=torch.float64),
        torch.tensor([h], dtype=torch.float64),
    )[0].numpy()
    got = np.unique(np.round(got, 9), axis=0)
    np.testing.assert_allclose(got, ref, atol=1e-7)


def test_cylinder_is_its_square_cuboid():
    v = torch.tensor([[0.0, 0, 0, 1, 0, 0, 0.1]])
    c = shape_corners(1, v)[0].numpy()
    np.testing.assert_allclose(np.sort(np.abs(c[:, 1])), 0.1)
    np.testing.assert_allclose(np.sort(np.abs(c[:, 2])), 0.1)


def test_the_strip_spectrum_is_numpys_dft_and_the_spectrum_config_warm_starts():
    """StripNet's spectrum (model.strip_spectrum) is numpy's real FFT of each plane's
    column sums less their mean, at 1-255 cycles, scaled to mean 1; cpu-spectrum-ft
    warm-starts from cpu-attr-ft with the head's first layer widened and only the
    spectrum's FC fresh."""
    import numpy as np
    import torch
    from bridgerecon.models import BridgeNet, StripNet
    from bridgerecon.train import warm_start_tensors

    net = StripNet(spectrum=True)
    x = torch.rand(2, 96, 512, generator=torch.Generator().manual_seed(0))
    col = x.reshape(2, 3, 32, 512).sum(2).numpy().astype(np.float64)
    ref = np.abs(np.fft.rfft(col - col.mean(2, keepdims=True), axis=2))[..., 1:256]
    ref /= ref.mean(2, keepdims=True)
    got = net.spectrum_of(x).detach().numpy()
    assert got.shape == (2, 3, 255) and np.abs(got - ref).max() < 1e-4
    assert net(x).shape == (2, 256 + 64) and net.out_dim == 320
    by = {p.stem: load_config(p) for p in CONFIGS}
    old, new = (BridgeNet(by[n].model).state_dict() for n in ("cpu-attr-ft", "cpu-spectrum-ft"))
    same, grown = warm_start_tensors(new, old)
    assert grown == ["encoder.attributes.0.weight"]
    assert {k for k in new if k not in same} == {
        k for k in new if k.startswith("encoder.strip.spectrum.")
    }
