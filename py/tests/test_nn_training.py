"""The teacher-forced loss against a hand computation; training steps; train/resume."""

import copy
import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import bridgerecon_rs as rs
from bridgerecon import data
from bridgerecon.losses import tree_loss
from bridgerecon.models import BridgeNet
from bridgerecon.train import run_epoch, train
from nn_helpers import tiny_config

CUBOID = {"type": "cuboid", "a": [0.0, 0.0, 0.0], "b": [0.5, 0.0, 0.0], "w": 0.1, "h": 0.2}
CYL = {"type": "cylinder", "a": [0.0, 0.2, 0.0], "b": [0.0, 0.2, 0.4], "r": 0.03}
SIM = {"type": "translate1d", "count": 4, "distance": 0.1, "dir": [1.0, 0.0, 0.0]}
TREE = ["split", ["shape", CUBOID], ["similar", ["shape", CYL], SIM]]


def _ce(logits, k):
    z = logits - logits.max()
    return float(np.log(np.exp(z).sum()) - z[k])


def _corners(shape):
    """Corners from export's mesh (the cuboid, or the cylinder's square cuboid)."""
    import tempfile

    if shape["type"] == "cylinder":
        shape = {
            "type": "cuboid",
            "a": shape["a"],
            "b": shape["b"],
            "w": 2 * shape["r"],
            "h": 2 * shape["r"],
        }
    with tempfile.TemporaryDirectory() as d:
        rs.export_tree(["shape", shape], [0, 0, 0, 1, 1, 0, 1], ply=f"{d}/m.ply")
        v, _ = rs.read_mesh(f"{d}/m.ply")
    return np.unique(np.round(v, 12), axis=0)


def h(net, name, x):
    """A head's outputs as float64 numpy arrays."""
    o = getattr(net, name)(x)
    return [t.double().numpy() for t in (o if isinstance(o, tuple) else (o,))]


def _chamfer(p, q):
    d = np.linalg.norm(p[:, None] - q[None], axis=2)
    return d.min(1).mean() + d.min(0).mean()


def _net_target_code(cfg, tree, seed):
    """A seeded tiny network, ``tree``'s flattened targets and one random root code."""
    torch.manual_seed(seed)
    net = BridgeNet(cfg.model).eval()
    target = data.flatten_targets(json.dumps(tree), cfg.model.occupancy_resolution)
    return net, target, torch.randn(1, 128)


def test_teacher_forced_loss_equals_hand_computation():
    cfg = tiny_config()
    net, target, code = _net_target_code(cfg, TREE, 3)
    with torch.no_grad():
        loss, st = tree_loss(net, code, [target], cfg.loss)
        left, right = net.split(code)
        child, params = net.similar(right)
        ce_nodes = [
            _ce(h(net, "node_cls", code)[0][0], 0),
            _ce(h(net, "node_cls", left)[0][0], 2),
            _ce(h(net, "node_cls", right)[0][0], 1),
            _ce(h(net, "node_cls", child)[0][0], 2),
        ]
        ce_kinds = [
            _ce(h(net, "shape_cls", left)[0][0], 0),
            _ce(h(net, "shape_cls", child)[0][0], 1),
        ]
        cub = h(net, "cuboid", left)[0][0]
        cyl = h(net, "cylinder", child)[0][0]
        p = params.double().numpy()[0]
    l_cls = np.mean(ce_nodes) + np.mean(ce_kinds)
    pred_cub = {
        "type": "cuboid",
        "a": cub[0:3].tolist(),
        "b": cub[3:6].tolist(),
        "w": abs(cub[6]),
        "h": abs(cub[7]),
    }
    pred_cyl = {
        "type": "cylinder",
        "a": cyl[0:3].tolist(),
        "b": cyl[3:6].tolist(),
        "r": abs(cyl[6]),
    }
    l_shape = np.mean(
        [
            _chamfer(_corners(pred_cub), _corners(CUBOID)),
            _chamfer(_corners(pred_cyl), _corners(CYL)),
        ]
    )
    gt = np.array([1, 0, 0, 4, 0.1, 1, 0, 0] + [0] * 8, dtype=np.float64)
    w = np.ones(13)
    w[0], w[1] = 1.0, 10.0  # translate-1D: count, distance
    l_sim = _ce(p[:3], 0) + np.mean((w * (p[3:] - gt[3:])) ** 2)
    expect = 1 * l_cls + 20 * l_shape + 5 * l_sim
    assert st["nodes"] == 4 and st["shapes"] == 2 and st["similars"] == 1
    assert st["l_cls"] == pytest.approx(l_cls, rel=1e-5)
    assert st["l_shape"] == pytest.approx(l_shape, rel=1e-4)
    assert st["l_sim"] == pytest.approx(l_sim, rel=1e-5)
    assert float(loss) == pytest.approx(expect, rel=1e-4)


REFLECT = {"type": "reflect", "offset": 0.2, "normal": [1.0, 0.0, 0.0]}
TREE_WEIGHTED = ["split", ["similar", ["shape", CYL], SIM], ["similar", ["shape", CUBOID], REFLECT]]


def test_lsim_weights_counts_reflections_directions_and_extents_by_hand():
    """loss.count_relative, loss.reflect, loss.direction and loss.extent against Lsim by
    hand."""
    cfg = tiny_config()
    cfg.loss.count_relative, cfg.loss.reflect, cfg.loss.direction = 8.0, 5.0, 3.0
    net, target, code = _net_target_code(cfg, TREE_WEIGHTED, 4)
    with torch.no_grad():
        _, st = tree_loss(net, code, [target], cfg.loss)
        left, right = net.split(code)
        p_tr = net.similar(left)[1].double().numpy()[0]
        p_re = net.similar(right)[1].double().numpy()[0]
    gt_tr = np.array([1, 0, 0, 4, 0.1, 1, 0, 0] + [0] * 8, dtype=np.float64)
    gt_re = np.array([0, 0, 1, 0.2, 1, 0, 0] + [0] * 9, dtype=np.float64)
    e_tr = p_tr[3:] - gt_tr[3:]
    e_tr[0] = 8.0 * e_tr[0] / 4  # the count's error relative to the true count 4
    e_tr[1] *= 10.0  # distance
    e_tr[2:5] *= 3.0  # direction
    e_re = p_re[3:] - gt_re[3:]
    e_re[0:4] *= 5.0  # offset, normal
    l_sim = np.mean(
        [_ce(p_tr[:3], 0) + np.mean(e_tr**2), _ce(p_re[:3], 2) + np.mean(e_re**2)]
    )
    assert st["similars"] == 2
    assert st["l_sim"] == pytest.approx(l_sim, rel=1e-5)
    # loss.extent adds the copies' extent (count - 1)·distance relative to the truth's
    # (3 · 0.1 = 0.3, above the 0.05 floor) to the translation's sum over 13
    cfg.loss.extent = 2.0
    with torch.no_grad():
        _, st_e = tree_loss(net, code, [target], cfg.loss)
    e_ext = 2.0 * ((p_tr[3] - 1) * abs(p_tr[4]) - 0.3) / 0.3
    l_sim_e = np.mean(
        [
            _ce(p_tr[:3], 0) + (np.sum(e_tr**2) + e_ext**2) / 13,
            _ce(p_re[:3], 2) + np.mean(e_re**2),
        ]
    )
    assert st_e["l_sim"] == pytest.approx(l_sim_e, rel=1e-5)
    cfg.loss.extent = 0.0
    # the defaults are the plain squared errors of the hand computation above
    cfg.loss.count_relative, cfg.loss.reflect, cfg.loss.direction = 0.0, 1.0, 1.0
    with torch.no_grad():
        _, st0 = tree_loss(net, code, [target], cfg.loss)
    e_tr = p_tr[3:] - gt_tr[3:]
    e_tr[0] *= cfg.loss.count
    e_tr[1] *= 10.0
    e_re = p_re[3:] - gt_re[3:]
    l_sim0 = np.mean(
        [_ce(p_tr[:3], 0) + np.mean(e_tr**2), _ce(p_re[:3], 2) + np.mean(e_re**2)]
    )
    assert st0["l_sim"] == pytest.approx(l_sim0, rel=1e-5)


def _tiny_samples(n, cfg):
    out = [data.make_sample(s, cfg) for s in range(40, 40 + 6 * n)]
    return [s for s in out if s is not None and len(s["tree"]["type"]) <= 30][:n]


def test_a_few_steps_lower_the_loss():
    cfg = tiny_config()
    torch.manual_seed(0)
    samples = _tiny_samples(3, cfg)
    net = BridgeNet(cfg.model)
    opt = torch.optim.Adam(net.tree_parameters(), lr=3e-3)
    order = list(range(len(samples)))
    before = run_epoch(net, samples, cfg, None, order)["loss"]
    cfg.train.batch_size = 3
    for _ in range(15):
        run_epoch(net, samples, cfg, opt, order)
    after = run_epoch(net, samples, cfg, None, order)["loss"]
    assert after < 0.7 * before


def test_train_writes_checkpoints_metrics_and_resumes(tmp_path):
    cfg = tiny_config()
    cfg.train.epochs = 1
    r1 = train(cfg, tmp_path, progress=False, log=lambda *_: None)
    assert len(r1["history"]) == 1
    for f in ("last.pt", "best.pt", "metrics.json", "curve.png", "data/train.pt"):
        assert (tmp_path / f).exists(), f
    cfg.train.epochs = 2
    r2 = train(cfg, tmp_path, progress=False, log=lambda *_: None)
    hist = json.loads((tmp_path / "metrics.json").read_text())
    assert [h["epoch"] for h in hist] == [0, 1]
    assert r2["history"][0] == r1["history"][0]
    assert hist[1]["lr"] < hist[0]["lr"]


def test_splits_are_disjoint():
    cfg = tiny_config()
    sets = [set(data.split_seeds(cfg, s)) for s in ("train", "val", "test")]
    assert not (sets[0] & sets[1]) and not (sets[0] & sets[2]) and not (sets[1] & sets[2])


def test_attribute_targets_and_head():
    """The attribute head's targets are the generator's parameters (data.ATTRIBUTES),
    and its loss falls in a few steps; a warm start takes every tensor of the same name
    and shape from a model without probes and starts the rest fresh."""
    cfg = tiny_config()
    cfg.model.attribute_head = 1
    cfg.loss.attributes = 1.0
    d = rs.synth_training_sample(4, size=16, views=(2, 2), points=(16, 16),
                                 dense_samples=2000, tower_resolution=8)
    p = json.loads(d["params_json"])
    t = data.attribute_targets(d["params_json"])
    assert t.shape == (len(data.ATTRIBUTES),)
    truss = p["family"].endswith("truss")
    stayed = p["family"].startswith("cable_stayed")
    for k, (name, classes) in enumerate(data.ATTRIBUTES.items()):
        unused = (name in data.TRUSS_ONLY and not truss) or (
            name in data.CABLE_STAYED_ONLY and not stayed
        )
        if unused:
            assert t[k] == -1, name
            continue
        v = min(p[name], 6) if name == "aux_piers" else p[name]
        assert classes[t[k]] == v, name
    # a box-girder suspension bridge has no truss or cable-plane labels
    q = dict(p, family="suspension_box")
    u = data.attribute_targets(json.dumps(q))
    names = list(data.ATTRIBUTES)
    for name in (*data.TRUSS_ONLY, *data.CABLE_STAYED_ONLY):
        assert u[names.index(name)] == -1, name
    assert u[names.index("family")] == 3
    torch.manual_seed(0)
    samples = _tiny_samples(3, cfg)
    net = BridgeNet(cfg.model)
    opt = torch.optim.Adam(net.tree_parameters(), lr=3e-3)
    order = list(range(len(samples)))
    cfg.train.batch_size = 3
    before = run_epoch(net, samples, cfg, None, order)
    for _ in range(15):
        run_epoch(net, samples, cfg, opt, order)
    after = run_epoch(net, samples, cfg, None, order)
    assert after["l_attr"] < 0.7 * before["l_attr"]
    assert 0.0 <= after["attribute_acc"] <= 1.0


def test_warm_start_across_a_model_change(tmp_path):
    cfg = tiny_config()
    cfg.train.epochs = 1
    train(cfg, tmp_path / "a", progress=False, log=lambda *_: None)
    cfg2 = tiny_config()
    cfg2.train.epochs = 1
    cfg2.model.probe_points = 8
    cfg2.model.probe_widths = [8, 16]
    lines = []
    r = train(cfg2, tmp_path / "b", progress=False, log=lines.append, init=tmp_path / "a/best.pt")
    warm = [x for x in lines if x.startswith("warm start")]
    assert len(warm) == 1 and "encoder.probes.mlp.0.weight" in warm[0], lines
    assert "encoder.fusion.0.weight" in warm[0] and "node_cls" not in warm[0]
    a = torch.load(tmp_path / "a/best.pt", weights_only=False)["model"]
    # trained one epoch on from the warm start, so only compare the untouched box nets
    b = r["model"].state_dict()
    assert torch.equal(a["obb_bird.head.0.weight"], b["obb_bird.head.0.weight"])


def test_warm_start_widens_the_attribute_head_for_the_deck_strip():
    """Adding the deck strip widens the attribute head's first layer: the start's
    columns are kept and the strip's start at zero, so the warm-started encoder gives
    the start's codes and attribute logits until training weighs the strip."""
    from bridgerecon.train import warm_start_tensors

    cfg = tiny_config()
    cfg.model.probe_points = 8
    cfg.model.probe_widths = [8, 16]
    cfg.model.attribute_head = 1
    torch.manual_seed(0)
    start = BridgeNet(cfg.model).eval()
    cfg2 = copy.deepcopy(cfg)
    cfg2.model.deck_strip = 1
    net = BridgeNet(cfg2.model).eval()
    same, grown = warm_start_tensors(net.state_dict(), start.state_dict())
    assert grown == ["encoder.attributes.0.weight"]
    assert set(net.state_dict()) - set(same) == {
        k for k in net.state_dict() if k.startswith("encoder.strip.")
    }
    net.load_state_dict(same, strict=False)
    w = net.encoder.attributes[0].weight
    n0 = start.encoder.attributes[0].weight.shape[1]
    assert torch.equal(w[:, :n0], start.encoder.attributes[0].weight)
    assert not w[:, n0:].any() and w.shape[1] == n0 + net.encoder.strip.out_dim
    s = data.make_sample(2, cfg2)
    b = data.collate([s])
    with torch.no_grad():
        c0, l0 = start.encoder.encode(b["views"], b["points"], b["probes"], b["profile"])
        c1, l1 = net.encoder.encode(b["views"], b["points"], b["probes"], b["profile"], b["strip"])
    assert torch.equal(c0, c1) and torch.allclose(l0, l1, atol=1e-6)
    # a strip of other contents changes nothing yet either
    with torch.no_grad():
        _, l2 = net.encoder.encode(
            b["views"], b["points"], b["probes"], b["profile"], torch.rand_like(b["strip"])
        )
    assert torch.allclose(l0, l2, atol=1e-6)


def test_count_targets_are_the_generators_counts_and_their_loss_is_by_hand():
    """data.count_targets reads the tree's panel row and first cable family: their
    counts are the generator's ``panels_per_half`` and ``cables_per_side`` (the
    hangers' in a suspension bridge); attribute_loss adds count_weight × each count's mean squared
    log error over the bridges that have it, beside the classes' cross-entropy."""
    import torch.nn.functional as F
    from bridgerecon.losses import attribute_loss
    from bridgerecon.models import ATTRIBUTE_CLASSES, ATTRIBUTE_LOGITS, NUM_COUNTS

    seen = set()
    for seed in range(8):
        d = rs.synth_training_sample(seed, size=16, views=(2, 2), points=(16, 16),
                                     dense_samples=2000, tower_resolution=8)
        p = json.loads(d["params_json"])
        c = data.count_targets(d["tree_json"])
        assert c.shape == (len(data.COUNTS),) == (NUM_COUNTS,)
        assert np.exp(c[0]) == pytest.approx(d["panels_per_half"], rel=1e-5)
        if p["family"].startswith("cable_stayed"):
            assert np.exp(c[1]) == pytest.approx(p["cables_per_side"], rel=1e-5)
        else:  # the hangers' family
            assert np.exp(c[1]) >= 2 and np.exp(c[1]) == pytest.approx(round(np.exp(c[1])))
        seen.add(p["family"].split("_")[0])
    assert seen == {"cable", "suspension"}, seen
    g = torch.Generator().manual_seed(0)
    logits = torch.randn(3, ATTRIBUTE_LOGITS + NUM_COUNTS, generator=g)
    targets = torch.tensor([[0, 1, 2, 0, 1, 0, 3, 2], [1, 0, -1, -1, -1, -1, 0, -1],
                            [3, 2, 0, 1, 0, 1, 6, 1]])
    counts = torch.tensor([[2.0, 3.0], [1.0, float("nan")], [4.0, 2.5]])
    ce, k = 0.0, 0
    for a, n in enumerate(ATTRIBUTE_CLASSES):
        ok = targets[:, a] >= 0
        ce += float(F.cross_entropy(logits[ok, k : k + n], targets[ok, a]))
        k += n
    ce /= len(ATTRIBUTE_CLASSES)
    e0 = logits[:, k] - counts[:, 0]
    e1 = logits[[0, 2], k + 1] - counts[[0, 2], 1]
    want = ce + 0.5 * (float((e0**2).mean()) + float((e1**2).mean()))
    got, _, _ = attribute_loss(logits, targets, counts, 0.5)
    assert float(got) == pytest.approx(want, rel=1e-6)
    # without count columns (or targets) only the classes count
    assert float(attribute_loss(logits[:, :k], targets, counts)[0]) == pytest.approx(ce, rel=1e-6)
    assert float(attribute_loss(logits, targets)[0]) == pytest.approx(ce, rel=1e-6)


def test_warm_start_adds_the_count_outputs_without_changing_the_code():
    """From a model without counts to one with them (model.attribute_counts): the
    head's last layer gains output rows, the fusion input columns, all at zero, so the
    codes and the old logits are the start's; the new outputs start at log n = 0."""
    from bridgerecon.train import warm_start_tensors

    cfg = tiny_config()
    cfg.model.probe_points = 8
    cfg.model.probe_widths = [8, 16]
    cfg.model.attribute_head = 1
    torch.manual_seed(1)
    start = BridgeNet(cfg.model).eval()
    cfg2 = copy.deepcopy(cfg)
    cfg2.model.attribute_counts = 1
    net = BridgeNet(cfg2.model).eval()
    same, grown = warm_start_tensors(net.state_dict(), start.state_dict())
    assert sorted(grown) == [
        "encoder.attributes.2.bias", "encoder.attributes.2.weight", "encoder.fusion.0.weight"
    ]
    assert set(same) == set(net.state_dict())
    net.load_state_dict(same)
    b = data.collate([data.make_sample(2, cfg2)])
    with torch.no_grad():
        c0, l0 = start.encoder.encode(b["views"], b["points"], b["probes"], b["profile"])
        c1, l1 = net.encoder.encode(b["views"], b["points"], b["probes"], b["profile"])
    assert torch.allclose(c0, c1, atol=1e-6)
    assert torch.allclose(l1[:, : l0.shape[1]], l0, atol=1e-6) and not l1[:, l0.shape[1] :].any()


class _HandHeads:
    """Heads of a hand-made decoder: code[0] is the node type (0 split, 1 similar, 2
    cuboid), a split's children are two translate-1D nodes (the first with 5 copies
    0.1 apart, the second 7 copies 0.2 apart), each over one cuboid."""

    def __call__(self, name, code):
        b = code.shape[0]
        if name == "node_cls":
            logits = np.zeros((b, 3), np.float32)
            logits[np.arange(b), code[:, 0].astype(int)] = 1.0
            return (logits,)
        if name == "split":
            left, right = np.zeros_like(code), np.zeros_like(code)
            left[:, 0], right[:, 0], right[:, 1] = 1, 1, 1
            return left, right
        if name == "similar":
            child = np.zeros_like(code)
            child[:, 0] = 2
            p = np.zeros((b, 16), np.float32)
            p[:, 0] = 1
            p[:, 3] = np.where(code[:, 1] > 0, 7, 5)
            p[:, 4] = np.where(code[:, 1] > 0, 0.2, 0.1)
            p[:, 5] = 1
            return child, p
        if name == "shape_cls":
            return (np.tile(np.float32([1, 0, 0]), (b, 1)),)
        if name == "cuboid":
            return (np.tile(np.float32([0, 0, 0, 0.1, 0.1, 0.1, 0, 0]), (b, 1)),)
        raise AssertionError(name)


def test_decoding_places_the_heads_copy_counts_in_pre_order():
    """decode with the encoder's log copy counts: the first translate-1D node in
    pre-order (the split's first child) gets round(exp(log n)) copies, its spacing kept
    ("spacing") or its span ("span": 0.1 · 4 / 7 for 8 copies); the second keeps the
    decoder's 7; "none" keeps both."""
    from bridgerecon.evaluate import decode

    codes = np.zeros((1, 128), np.float32)
    counts = np.float32([[np.log(8.2), np.log(3.0)]])

    def rows(mode):
        root = decode(_HandHeads(), codes, counts=counts, count_mode=mode)[0]["root"]
        assert root[0] == "split"
        return [(n[2]["count"], n[2]["distance"]) for n in root[1:]]

    assert rows("none") == [(5, pytest.approx(0.1)), (7, pytest.approx(0.2))]
    assert rows("spacing") == [(8, pytest.approx(0.1)), (7, pytest.approx(0.2))]
    assert rows("span") == [(8, pytest.approx(0.1 * 4 / 7)), (7, pytest.approx(0.2))]
    with pytest.raises(ValueError, match="count_mode"):
        decode(_HandHeads(), codes, counts=counts, count_mode="mean")


def test_the_attribute_path_gets_its_own_rate():
    """train.attribute_lr: Adam's second group holds exactly the attribute head's and
    the close-ups' parameters, at that rate; the tree networks keep train.lr; 0 (the
    default) keeps one group."""
    from bridgerecon.train import param_groups

    cfg = tiny_config()
    cfg.model.probe_points = 16
    cfg.model.probe_widths = [8, 16]
    cfg.model.attribute_head = 1
    net = BridgeNet(cfg.model)
    assert len(param_groups(net, cfg)) == 1
    cfg.train.attribute_lr = 1e-2
    groups = param_groups(net, cfg)
    names = {id(p): n for n, p in net.named_parameters()}
    second = {names[id(p)] for p in groups[1]["params"]}
    assert groups[1]["lr"] == 1e-2 and "lr" not in groups[0]
    assert second == {
        n for n in names.values() if n.startswith(("encoder.attributes.", "encoder.probes.",
                                                    "encoder.profile."))
    }
    tree = {id(p) for p in net.tree_parameters()}
    assert {id(p) for g in groups for p in g["params"]} == tree
    opt = torch.optim.Adam(groups, lr=cfg.train.lr)
    assert [g["lr"] for g in opt.param_groups] == [cfg.train.lr, 1e-2]


def test_train_only_updates_the_named_networks_and_keeps_the_rest_as_at_inference(tmp_path):
    """train.only = ["node_cls"] (a root-reading classifier fitted onto shipped
    networks): after training, node_cls's weights moved, every other tensor (batch norm
    statistics included) is bit-identical to the start; an unknown name is refused."""
    from bridgerecon.train import param_groups

    cfg = tiny_config()
    cfg.model.node_cls_root = 1
    cfg.model.node_cls_norm = 1  # (deep levels of one node use the running statistics)
    cfg.data.train_count, cfg.data.val_count = 4, 2
    cfg.train.epochs, cfg.train.batch_size, cfg.train.lr = 2, 2, 1e-2
    cfg.train.only = ["node_cls"]
    torch.manual_seed(0)
    start = BridgeNet(cfg.model).state_dict()
    init = tmp_path / "init.pt"
    torch.save({"model": start, "config": cfg.to_dict(), "epoch": 0}, init)
    res = train(cfg, tmp_path / "run", progress=False, init=init, log=lambda *_: None)
    end = res["model"].state_dict()
    moved = sorted({k.split(".")[0] for k in start if not torch.equal(start[k], end[k])})
    assert moved == ["node_cls"]
    bad = copy.deepcopy(cfg)
    bad.train.only = ["node_cls", "decoder"]
    with pytest.raises(ValueError, match="decoder"):
        param_groups(BridgeNet(bad.model), bad)
    # train.fresh: the named network starts from its own initialisation, not the start's
    # (a start unlike any initialisation: every float tensor shifted by 0.5)
    shifted = {k: v + 0.5 if v.is_floating_point() else v for k, v in start.items()}
    torch.save({"model": shifted, "config": cfg.to_dict(), "epoch": 0}, init)
    cfg.train.epochs = 0
    cfg.train.fresh = ["node_cls"]
    res = train(cfg, tmp_path / "fresh", progress=False, init=init, log=lambda *_: None)
    got = res["model"].state_dict()
    assert torch.equal(got["node_cls.net.0.weight"], start["node_cls.net.0.weight"])
    assert torch.equal(got["split.net.0.weight"], shifted["split.net.0.weight"])
    cfg.train.fresh = ["nodecls"]
    with pytest.raises(ValueError, match="nodecls"):
        train(cfg, tmp_path / "typo", progress=False, init=init, log=lambda *_: None)
