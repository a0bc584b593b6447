"""The box networks' data, training and evaluation (paper §2.2.1).

Targets follow docs/model-bundle.md. With the bird view's ``map`` (``origin`` = world
(x, y) of the top-left corner, square pixels of ``pixel_size`` metres, S pixels) and
W = S · pixel_size:

* ``obb_xy`` = ((tx − x0) / W, (y0 − ty) / W, rz, dx / W, dy / W);
* ``obb_z`` = ((tz − z_bottom) / H, dz / H) with the front view's H = S · pixel_size and
  z_bottom = its origin z − H.

The OBB is canonical (dx ≥ dy, rz in (−π/2, π/2]). At evaluation the front view is cut
with the *predicted* footprint, as at inference.
"""

from __future__ import annotations

import json
import math
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import bridgerecon_rs as rs
import numpy as np
import torch

from .config import Config
from .data import SPLIT_OFFSET
from .losses import obb_relative_loss
from .models import DIHEDRAL, BridgeNet, bird_transform

BOX_SEED_OFFSET = 500_000  # box samples use seeds apart from the tree samples'


def canonical_obb(b) -> np.ndarray:
    """(7,) with dx ≥ dy and rz in (−π/2, π/2] (the same box)."""
    tx, ty, rz, dx, dy, tz, dz = (float(x) for x in b)
    if dx < dy:
        dx, dy, rz = dy, dx, rz + math.pi / 2
    rz = rz - math.pi * math.floor(rz / math.pi + 0.5)
    if rz <= -math.pi / 2:
        rz += math.pi
    return np.array([tx, ty, rz, dx, dy, tz, dz])


def bird_input(points: np.ndarray, cfg: Config) -> tuple[np.ndarray, dict[str, Any]]:
    """(C, S, S) float32 bird view of a world cloud and its map."""
    s = cfg.model.bird_size
    sph = rs.sphere_filter(points, k=cfg.box.sphere_k)
    bv = rs.bird_view(points, s, s, sphere=sph, height_channel=True)
    return np.asarray(bv["image"], dtype=np.float32), bv["map"]


def front_input(points: np.ndarray, footprint, cfg: Config) -> tuple[np.ndarray, dict[str, Any]]:
    s = cfg.model.bird_size
    fv = rs.front_view(points, [float(x) for x in footprint], s, s, height_channel=True)
    return np.asarray(fv["image"], dtype=np.float32), fv["map"]


def xy_target(obb: np.ndarray, bmap: dict[str, Any], s: int) -> np.ndarray:
    w = s * bmap["pixel_size"]
    x0, y0 = bmap["origin"]
    return np.array([(obb[0] - x0) / w, (y0 - obb[1]) / w, obb[2], obb[3] / w, obb[4] / w])


def xy_decode(v, bmap: dict[str, Any], s: int) -> np.ndarray:
    """Footprint (tx, ty, rz, dx, dy) in metres from an ``obb_xy`` output."""
    w = s * bmap["pixel_size"]
    x0, y0 = bmap["origin"]
    return np.array([x0 + v[0] * w, y0 - v[1] * w, v[2], abs(v[3]) * w, abs(v[4]) * w])


def z_target(obb: np.ndarray, fmap: dict[str, Any], s: int) -> np.ndarray:
    h = s * fmap["pixel_size"]
    bottom = fmap["origin"][1] - h
    return np.array([(obb[5] - bottom) / h, obb[6] / h])


def z_decode(v, fmap: dict[str, Any], s: int) -> np.ndarray:
    h = s * fmap["pixel_size"]
    bottom = fmap["origin"][1] - h
    return np.array([bottom + v[0] * h, abs(v[1]) * h])


def make_box_sample(seed: int, cfg: Config) -> dict[str, Any] | None:
    """A world dense cloud from a written synthetic workspace → views and targets; None
    when the simulated dense cloud has fewer than 100 points."""
    with tempfile.TemporaryDirectory() as d:
        rs.synth_write_sample(
            d,
            seed,
            preset=cfg.data.preset,
            image_size=(64, 48),
            views=2,
            dense_samples=cfg.box.dense_samples,
            sparse_points=100,
        )
        pts = np.asarray(rs.read_points(str(Path(d) / "dense/fused.ply"))["positions"])
        o = json.loads((Path(d) / "labels/obb.json").read_text())
    if len(pts) < 100:  # a sample whose simulated dense cloud is (nearly) empty
        return None
    obb = canonical_obb([o[k] for k in ("tx", "ty", "rz", "dx", "dy", "tz", "dz")])
    s = cfg.model.bird_size
    bird, bmap = bird_input(pts, cfg)
    front, fmap = front_input(pts, obb[:5], cfg)
    return {
        "seed": seed,
        "obb": obb,
        "bird": bird,
        "front": front,
        "xy": xy_target(obb, bmap, s),
        "z": z_target(obb, fmap, s),
        "points": pts,
    }


def box_cache_key(cfg: Config, count: int) -> str:
    """What a cached split depends on: the sample generation and rasterisation settings
    (not the training settings, so changing epochs or the loss reuses the cache)."""
    return json.dumps(
        {
            "count": count,
            "dense_samples": cfg.box.dense_samples,
            "sphere_k": cfg.box.sphere_k,
            "s": cfg.model.bird_size,
            "preset": cfg.data.preset,
            "seed": cfg.data.seed,
        },
        sort_keys=True,
    )


def make_box_split(cfg: Config, split: str, cache_dir=None, keep_points=False):
    n = {"train": cfg.box.train_count, "val": cfg.box.val_count, "test": cfg.box.test_count}[split]
    base = cfg.data.seed + SPLIT_OFFSET[split] + BOX_SEED_OFFSET
    path = Path(cache_dir) / f"box_{split}.pt" if cache_dir else None
    key = box_cache_key(cfg, n)
    if path is not None and path.exists() and not keep_points:
        blob = torch.load(path, weights_only=False)
        if blob.get("key") == key:
            return blob["samples"]
    with ThreadPoolExecutor(max_workers=2) as ex:
        samples = [
            r for r in ex.map(lambda k: make_box_sample(base + k, cfg), range(n)) if r is not None
        ]
    if not keep_points:
        for smp in samples:
            smp.pop("points")
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            torch.save({"key": key, "samples": samples}, path)
    return samples


def box_loss(pred: torch.Tensor, gt: torch.Tensor, eps: float) -> torch.Tensor:
    """The paper's ‖(pred − gt) / gt‖₂ with |gt| clamped to ≥ eps in the denominator
    (reported, not trained on: see :func:`bird_fit_loss`)."""
    if eps <= 0:
        return obb_relative_loss(pred, gt)
    den = torch.where(gt < 0, -1.0, 1.0) * gt.abs().clamp_min(eps)
    return torch.linalg.vector_norm((pred - gt) / den, dim=1).mean()


def bird_raw_target(xy: torch.Tensor) -> torch.Tensor:
    """``obb_xy`` targets (B, 5) → (B, 6) (tx, ty, cos 2rz, sin 2rz, dx, dy)."""
    rz = xy[:, 2:3]
    return torch.cat([xy[:, 0:2], torch.cos(2 * rz), torch.sin(2 * rz), xy[:, 3:5]], 1)


def bird_target_transform(t: torch.Tensor, flip_x: bool, flip_y: bool, transpose: bool):
    """The (B, 6) raw target of a bird view transformed by ``models.bird_transform``."""
    tx, ty, c, s, rest = t[:, 0:1], t[:, 1:2], t[:, 2:3], t[:, 3:4], t[:, 4:]
    if flip_x:
        tx, s = 1.0 - tx, -s
    if flip_y:
        ty, s = 1.0 - ty, -s
    if transpose:
        tx, ty, c = ty, tx, -c
    return torch.cat([tx, ty, c, s, rest], 1)


def bird_fit_loss(raw: torch.Tensor, t: torch.Tensor, angle_weight: float = 1.0) -> torch.Tensor:
    """Training loss of obb_bird, well-posed for every output and shaped like the IoU of
    a long thin box: ‖e‖₂ per sample (mean over the batch) with e = the centre error
    along / across the box over dx / dy, the log-ratios of the extents, and the
    doubled-angle vector error times ``angle_weight`` · dx / (2 dy) (a yaw error θ
    moves the box ends sideways by θ · dx / 2, a fraction θ · dx / (2 dy) of the width).

    ``raw`` (B, 6) = (tx, ty, c, s, log dx, log dy); ``t`` (B, 6) from
    :func:`bird_raw_target` (fractions of the view; ty downwards)."""
    rz = 0.5 * torch.atan2(t[:, 3], t[:, 2])
    ex = raw[:, 0] - t[:, 0]
    ey = -(raw[:, 1] - t[:, 1])  # the view's ty runs down, world y up
    cr, sr = torch.cos(rz), torch.sin(rz)
    dx, dy = t[:, 4], t[:, 5]
    w = angle_weight * dx / (2 * dy)
    e = torch.stack(
        [
            (cr * ex + sr * ey) / dx,
            (-sr * ex + cr * ey) / dy,
            raw[:, 4] - torch.log(dx),
            raw[:, 5] - torch.log(dy),
            w * (raw[:, 2] - t[:, 2]),
            w * (raw[:, 3] - t[:, 3]),
        ],
        1,
    )
    return torch.linalg.vector_norm(e, dim=1).mean()


def front_fit_loss(raw: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
    """Training loss of obb_front: ‖((tz' − tz) / dz, log dz' − log dz)‖₂, mean over the
    batch; ``raw`` = (tz, log dz), ``z`` = ``obb_z`` targets (fractions of the view)."""
    e = torch.stack([(raw[:, 0] - z[:, 0]) / z[:, 1], raw[:, 1] - torch.log(z[:, 1])], 1)
    return torch.linalg.vector_norm(e, dim=1).mean()


def _augment(name: str, x: torch.Tensor, t: torch.Tensor, g: torch.Generator):
    """Each sample under a random symmetry: one of the square's 8 for the bird view (with
    the matching target), a left-right mirror for the front view (targets unchanged)."""
    if name == "obb_front":
        m = torch.rand(len(x), generator=g) < 0.5
        x = x.clone()
        x[m] = x[m].flip(-1)
        return x, t
    k = torch.randint(0, len(DIHEDRAL), (len(x),), generator=g)
    xo, to = x.clone(), t.clone()
    for i, tr in enumerate(DIHEDRAL):
        m = k == i
        if m.any():
            xo[m] = bird_transform(x[m], *tr)
            to[m] = bird_target_transform(t[m], *tr)
    return xo, to


def train_boxes(
    cfg: Config, out: str | Path, model: BridgeNet | None = None, log=print
) -> BridgeNet:
    """Trains obb_bird and obb_front (each with its own Adam) into ``out/box.pt``, on
    :func:`bird_fit_loss` / :func:`front_fit_loss` with random view symmetries
    (``box.augment``); keeps each network's state of the best validation fit loss. The
    paper's relative error (``box_loss``) is logged beside it."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(cfg.train.seed)
    t0 = time.time()
    tr = make_box_split(cfg, "train", out / "data")
    va = make_box_split(cfg, "val", out / "data")
    log(f"box data: {len(tr)} train, {len(va)} val ({time.time() - t0:.0f} s)")
    model = model or BridgeNet(cfg.model)
    b = cfg.box
    gamma = (b.lr_final / b.lr) ** (1.0 / max(b.epochs - 1, 1))
    hist = []
    for name, key, inp in (("obb_bird", "xy", "bird"), ("obb_front", "z", "front")):
        net = getattr(model, name)
        opt = torch.optim.Adam(net.parameters(), lr=b.lr, betas=(0.9, 0.999))
        sched = torch.optim.lr_scheduler.ExponentialLR(opt, gamma)
        x = torch.from_numpy(np.stack([s[inp] for s in tr]))
        y = torch.from_numpy(np.stack([s[key] for s in tr])).float()
        xv = torch.from_numpy(np.stack([s[inp] for s in va]))
        yv = torch.from_numpy(np.stack([s[key] for s in va])).float()
        if name == "obb_bird":
            y, yv = bird_raw_target(y), bird_raw_target(yv)

            def fit(r, t):
                return bird_fit_loss(r, t, b.angle_weight)

            def report(v, t):  # the paper's relative error on the decoded outputs
                rz = 0.5 * torch.atan2(t[:, 3:4], t[:, 2:3])
                return box_loss(v, torch.cat([t[:, :2], rz, t[:, 4:]], 1), b.min_denominator)

            def raw_of(v):  # decoded outputs → raw (for the validation fit loss)
                return torch.cat([v[:, :2], bird_raw_target(v)[:, 2:4], v[:, 3:5].log()], 1)
        else:
            fit = front_fit_loss

            def report(v, t):
                return box_loss(v, t, b.min_denominator)

            def raw_of(v):
                return torch.cat([v[:, :1], v[:, 1:2].log()], 1)

        g = torch.Generator().manual_seed(cfg.train.seed)
        best, best_state = math.inf, None
        for ep in range(b.epochs):
            net.train()
            perm = torch.randperm(len(x), generator=g)
            tot = 0.0
            for i in range(0, len(x), b.batch_size):
                idx = perm[i : i + b.batch_size]
                if len(idx) < 2:  # batch norm needs two samples
                    continue
                xb, yb = x[idx], y[idx]
                if b.augment:
                    xb, yb = _augment(name, xb, yb, g)
                loss = fit(net.raw(xb), yb)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                tot += float(loss.detach()) * len(idx)
            sched.step()
            net.eval()
            with torch.no_grad():
                pv = net(xv)
                vf = float(fit(raw_of(pv), yv))
                vl = float(report(pv, yv))
            hist.append({"net": name, "epoch": ep, "train": tot / len(x), "val": vf, "val_rel": vl})
            if vf < best:
                best = vf
                best_state = {k: v.detach().clone() for k, v in net.state_dict().items()}
            if ep % 10 == 0 or ep == b.epochs - 1:
                log(f"{name} epoch {ep}: train {tot / len(x):.4f} val {vf:.4f} (relative {vl:.4f})")
        if best_state is not None:
            net.load_state_dict(best_state)
            log(f"{name}: kept the best validation fit {best:.4f}")
    torch.save(
        {
            "obb_bird": model.obb_bird.state_dict(),
            "obb_front": model.obb_front.state_dict(),
            "config": cfg.to_dict(),
        },
        out / "box.pt",
    )
    (out / "box_metrics.json").write_text(json.dumps(hist, indent=1))
    return model


def evaluate_boxes(model: BridgeNet, cfg: Config, samples=None) -> dict[str, Any]:
    """Test-split box IoU and relative error (roi's obb_iou / obb_loss) of the networks
    and of ``rs.estimate_obb_classical`` (same sphere filter)."""
    samples = samples or make_box_split(cfg, "test", keep_points=True)
    s = cfg.model.bird_size
    model.eval()
    ious, rel, c_ious, c_rel = [], [], [], []
    failed = 0
    for smp in samples:
        pts = smp["points"]
        bird, bmap = bird_input(pts, cfg)
        with torch.no_grad():
            xy = model.obb_bird(torch.from_numpy(bird)[None])[0].numpy()
        fp = xy_decode(xy, bmap, s)
        gt = smp["obb"]
        try:
            front, fmap = front_input(pts, fp, cfg)
        except rs.InvalidInputError:  # the predicted footprint holds no points
            failed += 1
            ious.append(0.0)
        else:
            with torch.no_grad():
                z = model.obb_front(torch.from_numpy(front)[None])[0].numpy()
            pred = canonical_obb(np.concatenate([fp, z_decode(z, fmap, s)]))
            ious.append(float(rs.obb_iou(pred, gt)))
            rel.append(float(rs.obb_loss(pred, gt)))
        cls = canonical_obb(rs.estimate_obb_classical(pts, k=cfg.box.sphere_k))
        c_ious.append(float(rs.obb_iou(cls, gt)))
        c_rel.append(float(rs.obb_loss(cls, gt)))
    return {
        "bridges": len(samples),
        "box_iou_mean": float(np.mean(ious)),
        "box_iou_median": float(np.median(ious)),
        "box_relative_error_mean": float(np.mean(rel)) if rel else None,
        "empty_front_views": failed,
        "classical_box_iou_mean": float(np.mean(c_ious)),
        "classical_box_iou_median": float(np.median(c_ious)),
        "classical_box_relative_error_mean": float(np.mean(c_rel)),
        "box_better_than_classical_rate": float(np.mean(np.array(ious) > np.array(c_ious))),
    }
