"""Losses (paper §2.2.1, §2.3.5): the OBB relative error and the teacher-forced tree loss

    L = λcls·Lcls + λshape·Lshape + λsim·Lsim          (paper: λ = 1, 20, 5)

computed along the ground-truth tree, level by level, every node of a level in one
batched call per head (the way ``crates/tree`` decodes):

* ``Lcls`` = mean over nodes of CE(node_cls) + mean over shape nodes of CE(shape_cls).
* ``Lshape`` = mean over shape nodes of the symmetric Chamfer (Euclidean, mean of both
  directions) between the 8 corners of the predicted and true cuboid; a cylinder is
  the cuboid of square section 2r; an irregular's box is its axis-aligned corners, plus
  ``loss.occupancy`` × the mean BCE of its occupancy grid.
* ``Lsim`` = mean over similar nodes of CE(one-hot logits, type) + the mean over the 13
  body entries of (w·(pred − gt))², w = ``loss.count`` for a copy count (counts reach
  ~140: at w = 1 their squared errors outweigh every other term, the cpu config uses
  0.3; with ``loss.count_relative`` > 0 the count's error is divided by the true count
  and weighted by that instead), 10 for a translation distance, 1000 for a translate-2D
  sag (~10⁻⁴, and copy i moves by i² · sag), ``loss.reflect`` for a reflection's offset
  and normal, ``loss.direction`` for a translate-1D direction, 1 otherwise; with
  ``loss.extent`` > 0, plus the relative errors of the copies' extents (count − 1)·step
  (:func:`similar_body_error`), their squares also over 13.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from .config import LossConfig
from .models import BridgeNet


def obb_relative_loss(pred: torch.Tensor, gt: torch.Tensor) -> torch.Tensor:
    """Paper eq. (5): ‖(pred − gt) / gt‖₂ per box (roi's ``obb_loss``), mean over the batch.
    pred, gt: (B, k)."""
    return torch.linalg.vector_norm((pred - gt) / gt, dim=1).mean()


def cuboid_corners(
    a: torch.Tensor, b: torch.Tensor, w: torch.Tensor, h: torch.Tensor
) -> torch.Tensor:
    """(N, 8, 3) corners of cuboids (DESIGN.md): axis a→b, ``w`` along
    normalize(axis × z) (x when the axis is vertical), ``h`` along axis × u."""
    axis = b - a
    d = axis / torch.linalg.vector_norm(axis, dim=1, keepdim=True).clamp_min(1e-12)
    z = torch.zeros_like(d)
    z[:, 2] = 1.0
    c = torch.linalg.cross(d, z, dim=1)
    cn = torch.linalg.vector_norm(c, dim=1, keepdim=True)
    x = torch.zeros_like(d)
    x[:, 0] = 1.0
    u = torch.where(cn < 1e-9, x, c / cn.clamp_min(1e-12))
    v = torch.linalg.cross(d, u, dim=1)
    hu = (0.5 * w)[:, None] * u
    hv = (0.5 * h)[:, None] * v
    out = []
    for end in (a, b):
        for su in (-1.0, 1.0):
            for sv in (-1.0, 1.0):
                out.append(end + su * hu + sv * hv)
    return torch.stack(out, dim=1)


def shape_corners(kind: int, vec: torch.Tensor) -> torch.Tensor:
    """(N, 8, 3) corners of shape vectors of one kind (0 cuboid (N, 8), 1 cylinder (N, 7),
    2 irregular box (N, 6))."""
    if kind == 0:
        return cuboid_corners(vec[:, 0:3], vec[:, 3:6], vec[:, 6], vec[:, 7])
    if kind == 1:
        return cuboid_corners(vec[:, 0:3], vec[:, 3:6], 2 * vec[:, 6], 2 * vec[:, 6])
    lo, hi = vec[:, 0:3], vec[:, 3:6]
    out = []
    for ix in (lo[:, 0], hi[:, 0]):
        for iy in (lo[:, 1], hi[:, 1]):
            for iz in (lo[:, 2], hi[:, 2]):
                out.append(torch.stack([ix, iy, iz], dim=1))
    return torch.stack(out, dim=1)


def corner_chamfer(p: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
    """(N,) symmetric Chamfer of corner sets (N, 8, 3): mean min distance both ways."""
    dist = torch.sqrt(((p[:, :, None, :] - q[:, None, :, :]) ** 2).sum(-1) + 1e-12)
    return dist.min(dim=2).values.mean(1) + dist.min(dim=1).values.mean(1)


def similar_weights(
    gt: torch.Tensor,
    count: float = 1.0,
    reflect: float = 1.0,
    direction: float = 1.0,
) -> torch.Tensor:
    """(N, 13) weights of the similar body entries given the true 16-vectors."""
    t = gt[:, :3].argmax(1)
    w = torch.ones(gt.shape[0], 13, dtype=gt.dtype)
    tr = t <= 1
    w[tr, 0] = count  # count
    w[t == 0, 2:5] = direction  # translate-1D dir
    w[t == 2, 0:4] = reflect  # offset, normal
    w[tr, 1] = 10.0  # distance / d1
    w[t == 1, 2] = 10.0  # d2
    w[t == 1, 9] = 1000.0  # sag[0] (vec16 index 12)
    w[t == 1, 10] = 1000.0  # sag[1]
    return w


#: The floor of a copy extent's denominator (local units, 1 = the box height): a
#: translation of one copy has none, and the smallest steps are ~0.01.
EXTENT_FLOOR = 0.05


def similar_body_error(
    params: torch.Tensor, gt: torch.Tensor, weights: LossConfig
) -> torch.Tensor:
    """(N, 15) weighted errors of the similar body: the 13 entries' w·(pred − gt) (Lsim
    sums their squares over 13) and two extent entries. With ``weights.count_relative`` >
    0 a translation's count error is relative, ``count_relative``·(pred − gt)/gt; with
    ``weights.extent`` > 0 the copies' extent (count − 1)·step of a translation's step
    (translate-1D: distance; translate-2D: d1 and d2) is scored relative to the truth's,
    ``extent``·(e_pred − e_gt)/max(e_gt, EXTENT_FLOOR) (zeros otherwise)."""
    rel = weights.count_relative > 0
    w = similar_weights(
        gt,
        weights.count_relative if rel else weights.count,
        weights.reflect,
        weights.direction,
    )
    err = params[:, 3:] - gt[:, 3:]
    if rel:
        tr = gt[:, :3].argmax(1) <= 1
        den = torch.where(tr, gt[:, 3].clamp_min(1.0), torch.ones_like(gt[:, 3]))
        err = torch.cat([err[:, :1] / den[:, None], err[:, 1:]], dim=1)
    ext = err.new_zeros(err.shape[0], 2)
    if weights.extent > 0:
        t = gt[:, :3].argmax(1)
        cols = []
        for rows, k in ((t <= 1, 4), (t == 1, 5)):  # the 16-vector's d / d1, and d2
            e_gt = (gt[:, 3] - 1) * gt[:, k].abs()
            e_pred = (params[:, 3] - 1) * params[:, k].abs()
            e_rel = (e_pred - e_gt) / e_gt.clamp_min(EXTENT_FLOOR)
            cols.append(torch.where(rows, weights.extent * e_rel, torch.zeros_like(e_rel)))
        ext = torch.stack(cols, dim=1)
    return torch.cat([w * err, ext], dim=1)


def attribute_loss(
    logits: torch.Tensor,
    targets: torch.Tensor,
    counts: torch.Tensor | None = None,
    count_weight: float = 1.0,
) -> tuple[torch.Tensor, int, int]:
    """Mean over the attributes (data.ATTRIBUTES) of the cross-entropy of the encoder's
    attribute ``logits`` (B, 27 [+ NUM_COUNTS]) against ``targets`` (B, A) (-1: no
    label); with count columns and ``counts`` (B, NUM_COUNTS) log targets (NaN: none),
    plus ``count_weight`` × the sum over the counts of their mean squared log error.
    Returns (loss, correct, labelled) (correct and labelled: the classes')."""
    from .models import ATTRIBUTE_CLASSES, ATTRIBUTE_LOGITS

    total, correct, labelled, k = logits.new_zeros(()), 0, 0, 0
    for a, n in enumerate(ATTRIBUTE_CLASSES):
        lg, t = logits[:, k : k + n], targets[:, a]
        k += n
        ok = t >= 0
        if ok.any():
            total = total + F.cross_entropy(lg[ok], t[ok])
            correct += int((lg[ok].argmax(1) == t[ok]).sum())
            labelled += int(ok.sum())
    total = total / len(ATTRIBUTE_CLASSES)
    extra = logits.shape[1] - ATTRIBUTE_LOGITS
    if extra > 0 and counts is not None:
        for c in range(extra):
            t = counts[:, c]
            ok = torch.isfinite(t)
            if ok.any():
                d = logits[ok, ATTRIBUTE_LOGITS + c] - t[ok]
                total = total + count_weight * (d * d).mean()
    return total, correct, labelled


def tree_loss(
    model: BridgeNet,
    codes: torch.Tensor,
    trees: list[dict[str, Any]],
    weights: LossConfig,
    similar_sink: list[tuple[torch.Tensor, torch.Tensor]] | None = None,
) -> tuple[torch.Tensor, dict[str, float]]:
    """Teacher-forced loss of root ``codes`` (B, 128) along ``trees`` (data.flatten_targets).
    Returns (L, stats) with the three terms and teacher-forced accuracies. A
    ``similar_sink`` list gets each level's (true, predicted) similar 16-vectors,
    detached ((N, 16) each; bench/similar_errors.py)."""
    level = [(b, 0) for b in range(len(trees))]
    cur = codes
    ce_node, n_node, correct_node = codes.new_zeros(()), 0, 0
    ce_kind, n_shape, correct_kind = codes.new_zeros(()), 0, 0
    shape_sum = codes.new_zeros(())
    sim_sum, n_sim, correct_sim = codes.new_zeros(()), 0, 0
    while level:
        types = torch.tensor([int(trees[b]["type"][i]) for b, i in level])
        roots = codes[torch.tensor([b for b, _ in level])] if model.node_cls.root else None
        logits = model.node_cls(cur, roots)
        ce_node = ce_node + F.cross_entropy(logits, types, reduction="sum")
        n_node += len(level)
        correct_node += int((logits.argmax(1) == types).sum())
        nxt_codes: list[torch.Tensor] = []
        nxt: list[tuple[int, int]] = []
        sel = [k for k, (b, i) in enumerate(level) if types[k] == 0]
        if sel:
            left, right = model.split(cur[sel])
            nxt_codes += [left, right]
            nxt += [(level[k][0], trees[level[k][0]]["children"][level[k][1]][0]) for k in sel]
            nxt += [(level[k][0], trees[level[k][0]]["children"][level[k][1]][1]) for k in sel]
        sel = [k for k, (b, i) in enumerate(level) if types[k] == 1]
        if sel:
            child, params = model.similar(cur[sel])
            nxt_codes.append(child)
            nxt += [(level[k][0], trees[level[k][0]]["children"][level[k][1]][0]) for k in sel]
            gt = torch.from_numpy(
                np.stack([trees[level[k][0]]["similar"][level[k][1]] for k in sel])
            )
            if similar_sink is not None:
                similar_sink.append((gt, params.detach()))
            gt_t = gt[:, :3].argmax(1)
            ce = F.cross_entropy(params[:, :3], gt_t, reduction="sum")
            body_err = similar_body_error(params, gt, weights)
            body = (body_err**2).sum() / 13
            sim_sum = sim_sum + ce + body
            n_sim += len(sel)
            correct_sim += int((params[:, :3].argmax(1) == gt_t).sum())
        sel = [k for k, (b, i) in enumerate(level) if types[k] == 2]
        if sel:
            sc = cur[sel]
            kinds = torch.tensor([int(trees[level[k][0]]["shape_kind"][level[k][1]]) for k in sel])
            kl = model.shape_cls(sc)
            ce_kind = ce_kind + F.cross_entropy(kl, kinds, reduction="sum")
            correct_kind += int((kl.argmax(1) == kinds).sum())
            n_shape += len(sel)
            for kind, head, nv in ((0, model.cuboid, 8), (1, model.cylinder, 7)):
                idx = [j for j in range(len(sel)) if kinds[j] == kind]
                if not idx:
                    continue
                pred = head(sc[idx])
                gt = torch.from_numpy(
                    np.stack(
                        [trees[level[sel[j]][0]]["shape_vec"][level[sel[j]][1]][:nv] for j in idx]
                    )
                )
                shape_sum = (
                    shape_sum
                    + corner_chamfer(shape_corners(kind, pred), shape_corners(kind, gt)).sum()
                )
            idx = [j for j in range(len(sel)) if kinds[j] == 2]
            if idx:
                box, occ_logits = model.irregular.logits(sc[idx])
                keys = [level[sel[j]] for j in idx]
                gt_box = torch.from_numpy(np.stack([trees[b]["shape_vec"][i][:6] for b, i in keys]))
                gt_occ = torch.from_numpy(np.stack([trees[b]["occupancy"][i] for b, i in keys]))
                shape_sum = (
                    shape_sum
                    + corner_chamfer(shape_corners(2, box), shape_corners(2, gt_box)).sum()
                )
                bce = F.binary_cross_entropy_with_logits(occ_logits, gt_occ, reduction="none")
                shape_sum = shape_sum + weights.occupancy * bce.flatten(1).mean(1).sum()
        level = nxt
        cur = torch.cat(nxt_codes) if nxt_codes else cur[:0]
    l_cls = ce_node / max(n_node, 1) + ce_kind / max(n_shape, 1)
    l_shape = shape_sum / max(n_shape, 1)
    l_sim = sim_sum / max(n_sim, 1)
    total = weights.cls * l_cls + weights.shape * l_shape + weights.sim * l_sim
    stats = {
        "loss": float(total.detach()),
        "l_cls": float(l_cls.detach()),
        "l_shape": float(l_shape.detach()),
        "l_sim": float(l_sim.detach()),
        "nodes": n_node,
        "node_correct": correct_node,
        "shapes": n_shape,
        "kind_correct": correct_kind,
        "similars": n_sim,
        "sim_type_correct": correct_sim,
    }
    return total, stats
