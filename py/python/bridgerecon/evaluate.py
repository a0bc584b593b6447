"""Free decoding and evaluation against ground truth.

:func:`decode` runs the tree heads level by level (every node of a level in one batched
call per head, the way ``crates/tree`` decodes) from root codes, through either the torch
model (:class:`TorchHeads`) or a bundle's ONNX files in onnxruntime (:class:`OrtHeads`).
:func:`evaluate_samples` compares the decoded trees with the ground truth through
``bridgerecon_rs`` (``tree_compare``, ``tree_stats``, ``export_tree`` meshes,
``sample_surface`` and ``chamfer``), all in the bridge-local frame, whose height is 1,
so the Chamfer reported is Chamfer / bridge height, between :data:`SURFACE_POINTS`
samples of either surface by default (with the same metric between two samplings of
the truth, its floor, beside it). Like recon, a decoded tree first
has the translations whose copies would leave the box cut back
(``rs.tree_clamp_to_box``), after its repeated leaves are dropped
(``rs.tree_drop_duplicate_leaves``) and its directions near a box axis turned onto it.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path
from typing import Any

import bridgerecon_rs as rs
import numpy as np
import torch

from . import data
from .config import Config
from .onnx_export import SIGNATURES

#: Surface samples per model for the Chamfer, as the CLI's ``eval`` takes by default.
#: Two samplings of the same surface are apart by the samples' spacing alone: on the
#: synthetic test split's first 5 bridges, the true trees' floor is 0.0078 of their
#: height at 100 000 samples, 0.0045 at 300 000, 0.0025 at 1 000 000 and 0.0015 at
#: 3 000 000, and the fitted models' Chamfer 0.0280, 0.0247, 0.0228 and 0.0220.
SURFACE_POINTS = 1_000_000

#: The snap angles of recon's repairs after decoding (``ReconOptions::snap_angle`` and
#: ``snap_reflect_angle``; radians): translation directions, reflection normals.
SNAP_ANGLE, SNAP_REFLECT_ANGLE = 0.2, 0.8

#: The fit refuses trees of more components (``recon::FIT_MAX_COMPONENTS``: recon
#: keeps the decoder's numbers there).
FIT_MAX_COMPONENTS = 50_000

#: The identity OBB: bridge-local coordinates are the "world" (height dz = 1).
IDENTITY_OBB = [0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 1.0]


class TorchHeads:
    """The torch networks as numpy callables (eval mode, no gradients)."""

    def __init__(self, model):
        self.model = model.eval()
        self.node_cls_root = bool(model.node_cls.root)

    def __call__(self, name: str, *inputs: np.ndarray) -> tuple[np.ndarray, ...]:
        xs = [torch.from_numpy(np.ascontiguousarray(x)) for x in inputs]
        with torch.no_grad():
            enc = self.model.encoder
            if name == "encoder" and enc.counts:  # (code, the head's log copy counts)
                code, logits = enc.encode(*xs)
                return code.numpy(), logits[:, -enc.counts :].numpy()
            out = getattr(self.model, name)(*xs)
        out = out if isinstance(out, tuple) else (out,)
        return tuple(o.numpy() for o in out)


class OrtHeads:
    """A bundle's ONNX networks in onnxruntime (checks each file's sha256 first)."""

    def __init__(self, bundle: str | Path):
        import onnxruntime as ort

        from .onnx_export import sha256

        self.dir = Path(bundle)
        self.manifest = json.loads((self.dir / "manifest.json").read_text())
        self.sessions = {}
        for n, e in self.manifest["networks"].items():
            f = self.dir / e["file"]
            if sha256(f) != e["sha256"]:
                raise ValueError(f"{f}: sha256 differs from {self.dir / 'manifest.json'}")
            self.sessions[n] = ort.InferenceSession(str(f), providers=["CPUExecutionProvider"])
        # a node classifier that also reads the root code (model.node_cls_root)
        self.node_cls_root = len(self.sessions["node_cls"].get_inputs()) == 2

    def __call__(self, name: str, *inputs: np.ndarray) -> tuple[np.ndarray, ...]:
        ins, outs = SIGNATURES[name]
        if name == "encoder" and len(inputs) > 2:
            ins = [*ins, "probes", "profile", "strip"][: len(inputs)]
        if name == "node_cls" and len(inputs) == 2:
            ins = [*ins, "root"]
        return tuple(
            self.sessions[name].run(
                outs, {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in zip(ins, inputs)}
            )
        )


def _shape_dict(kind: int, v: np.ndarray, occ: np.ndarray | None) -> dict[str, Any]:
    v = [float(x) for x in v]
    if kind == 0:
        return {
            "type": "cuboid",
            "a": v[0:3],
            "b": v[3:6],
            "w": max(v[6], 1e-6),
            "h": max(v[7], 1e-6),
        }
    if kind == 1:
        return {"type": "cylinder", "a": v[0:3], "b": v[3:6], "r": max(v[6], 1e-6)}
    lo = np.minimum(v[0:3], v[3:6])
    hi = np.maximum(np.maximum(v[0:3], v[3:6]), lo + 1e-6)
    r = occ.shape[0]
    return {
        "type": "irregular",
        "min": [float(x) for x in lo],
        "max": [float(x) for x in hi],
        "resolution": [r, r, r],
        "occupancy": [float(x) for x in occ.reshape(-1)],
    }


def _similar_dict(p: np.ndarray) -> dict[str, Any]:
    p = np.asarray(p, dtype=np.float64).copy()
    if int(np.argmax(p[:3])) <= 1:
        p[3] = float(np.clip(np.round(p[3]), 1, 10000))
    return rs.similar_from_vec16(p)


#: What decoding does with the encoder's copy counts (``model.attribute_counts``): "none"
#: ignores them; "spacing" gives the first translate-1D and translate-2D node in
#: pre-order (the panel row, the first cable family: data.count_targets) the head's
#: count, keeping the decoded spacing; "span" keeps the decoded span instead (the
#: spacing scaled by (n - 1) / (n' - 1)).
COUNT_MODES = ("none", "spacing", "span")


def _with_count(p: np.ndarray, log_n: float, mode: str) -> np.ndarray:
    """A decoded similar vector with its count set to round(exp(log_n)) (``mode``)."""
    p = np.asarray(p, dtype=np.float64).copy()
    old = float(np.clip(np.round(p[3]), 1, 10000))
    new = float(np.clip(np.round(np.exp(min(log_n, 9.0))), 1, 10000))
    if mode == "span" and old > 1 and new > 1:
        k = 2 if int(np.argmax(p[:3])) == 1 else 1  # d1, d2 of a translate-2D
        p[4 : 4 + k] *= (old - 1) / (new - 1)
    p[3] = new
    return p


def decode(
    heads,
    codes: np.ndarray,
    *,
    max_depth: int = 160,
    max_nodes: int = 4000,
    counts: np.ndarray | None = None,
    count_mode: str = "none",
) -> list[dict[str, Any]]:
    """Decodes root codes (B, 128) into trees. Returns per bridge ``{"root": tree JSON
    root (Python objects), "truncated": bool, "error": str | None}``; at the depth or
    node limit the remaining nodes are decoded as shapes and the tree is flagged.
    ``counts`` (B, 2), the encoder's log copy counts, replace the decoded counts of the
    first translate-1D and translate-2D node of each tree (:data:`COUNT_MODES`)."""
    if count_mode not in COUNT_MODES:
        raise ValueError(f"count_mode must be one of {COUNT_MODES}, got {count_mode!r}")
    b_count = codes.shape[0]
    nodes: list[list[dict[str, Any]]] = [[] for _ in range(b_count)]
    truncated = [False] * b_count
    frontier = []
    for b in range(b_count):
        nodes[b].append({})
        frontier.append((b, 0))
    cur = codes.astype(np.float32)
    depth = 0
    while frontier:
        roots = (codes[[b for b, _ in frontier]].astype(np.float32),) if getattr(
            heads, "node_cls_root", False
        ) else ()
        (logits,) = heads("node_cls", cur, *roots)
        types = logits.argmax(1)
        for k, (b, i) in enumerate(frontier):
            if types[k] != 2 and (depth + 1 >= max_depth or len(nodes[b]) + 2 > max_nodes):
                types[k] = 2
                truncated[b] = True
        nxt, nxt_codes = [], []
        sel = np.flatnonzero(types == 0)
        if len(sel):
            left, right = heads("split", cur[sel])
            for side, arr in ((0, left), (1, right)):
                for k in sel:
                    b, i = frontier[k]
                    nodes[b].append({})
                    nodes[b][i].setdefault("children", [None, None])[side] = len(nodes[b]) - 1
                    nodes[b][i]["type"] = "split"
                    nxt.append((b, len(nodes[b]) - 1))
                nxt_codes.append(arr)
        sel = np.flatnonzero(types == 1)
        if len(sel):
            child, params = heads("similar", cur[sel])
            for j, k in enumerate(sel):
                b, i = frontier[k]
                nodes[b].append({})
                nodes[b][i].update(type="similar", children=[len(nodes[b]) - 1], params=params[j])
                nxt.append((b, len(nodes[b]) - 1))
            nxt_codes.append(child)
        sel = np.flatnonzero(types == 2)
        if len(sel):
            sc = cur[sel]
            (kl,) = heads("shape_cls", sc)
            kinds = kl.argmax(1)
            outs: dict[int, tuple[np.ndarray, ...]] = {}
            for kind, name in ((0, "cuboid"), (1, "cylinder"), (2, "irregular")):
                idx = np.flatnonzero(kinds == kind)
                if len(idx):
                    outs[kind] = (idx, *heads(name, sc[idx]))
            for kind, (idx, *res) in outs.items():
                for j, row in enumerate(idx):
                    b, i = frontier[sel[row]]
                    occ = res[1][j] if kind == 2 else None
                    nodes[b][i].update(type="shape", kind=kind, vec=res[0][j], occ=occ)
        frontier = nxt
        cur = np.concatenate(nxt_codes) if nxt_codes else cur[:0]
        depth += 1

    def build(ns: list[dict[str, Any]], i: int, given: dict[int, float]) -> Any:
        """The tree at node i, in pre-order (a similar node's parameters before its
        child's); ``given`` maps a translation type to the count still to be placed."""
        n = ns[i]
        if n["type"] == "split":
            left = build(ns, n["children"][0], given)
            return ["split", left, build(ns, n["children"][1], given)]
        if n["type"] == "similar":
            p = n["params"]
            kind = int(np.argmax(p[:3]))
            if kind in given:
                p = _with_count(p, given.pop(kind), count_mode)
            p = _similar_dict(p)
            return ["similar", build(ns, n["children"][0], given), p]
        return ["shape", _shape_dict(n["kind"], n["vec"], n["occ"])]

    out = []
    for b in range(b_count):
        given = {}
        if counts is not None and count_mode != "none":
            given = {k: float(counts[b, k]) for k in range(min(counts.shape[1], 2))}
        try:
            root = build(nodes[b], 0, given)
            out.append({"root": root, "truncated": truncated[b], "error": None})
        except (
            rs.BridgeReconError,
            ValueError,
        ) as e:  # an undecodable similar vector: reported, not fatal
            out.append({"root": None, "truncated": truncated[b], "error": str(e)})
    return out


def _surface(tree: Any, n: int, seed: int, tmp: Path) -> np.ndarray:
    ply = tmp / "m.ply"
    rs.export_tree(tree, IDENTITY_OBB, ply=str(ply))
    v, f = rs.read_mesh(str(ply))
    return rs.sample_surface(v, f.astype(np.int64), n, seed)


def encoder_inputs(chunk: list[dict[str, Any]]) -> tuple[np.ndarray, ...]:
    """The encoder's inputs for a chunk of samples, float32: views (grey and mask /255),
    points, and the close-ups (probes, profile, strip) the samples have."""
    views = np.stack([c["views"] for c in chunk]).astype(np.float32) / 255.0
    points = np.stack([c["points"] for c in chunk]).astype(np.float32)
    close = tuple(
        np.stack([c[k] for c in chunk]).astype(np.float32)
        for k in ("probes", "profile", "strip")
        if k in chunk[0]
    )
    return (views, points, *close)


def set_rows(
    pred: str,
    c: dict[str, Any],
    *,
    duplicate_tolerance: float = 0.02,
    deck_panels: bool = True,
    cable_fans: bool = True,
    pier_rows: bool = True,
    box_girder: bool = True,
    mirror_planes: bool = True,
    tower_heights: bool = True,
    abutment_deck_end: bool = True,
    fan_planes: bool = True,
    tower_places: bool = True,
) -> tuple[str, dict[str, Any]]:
    """What recon does to a decoded tree (JSON) between decoding and the fit, for the
    sample ``c`` (its box the true one): repeated leaves dropped, directions near a
    box axis turned onto it, the rows read from the sample's deck strip, the points
    above its deck and under it (see :func:`evaluate_samples`; with ``fan_planes`` and a
    sample that has its ``fit_cloud``, the cable fans then laid in the planes across the
    bridge that cloud shows along their stays, recon's ``set_fan_planes``; with
    ``tower_places``, the towers then placed along the bridge where the fans read them,
    recon's ``set_tower_places``), then translations
    whose copies leave the box cut; with ``box_girder``, a box girder's segment set to
    the deck's section where the panels are set (the sample's ``piers_band``, recon's
    ``set_box_girder``); with ``mirror_planes`` and a sample that has its ``fit_cloud``
    (``--fit-points``), first its mirror planes set: across the bridge onto the box's
    middle, along it where that cloud mirrors itself (recon's ``set_mirror_planes``,
    which reads the whole crop); with ``tower_heights``, then its towers stretched to
    the box's height (recon's ``set_tower_heights``); with ``pier_rows``, the
    abutment set under the deck's end (recon's ``set_abutment``): with
    ``abutment_deck_end``, where the panels placed it (their ``half_deck_m``), else
    where the points under the deck show it ending on a column. Returns the tree and
    what each step did (``duplicates``, ``snapped``, ``mirror_planes``,
    ``tower_heights``, ``deck_panels``, ``cable_fans``, ``fan_planes``, ``tower_places``,
    ``pier_rows``, ``abutment``,
    ``clamped``)."""
    rec: dict[str, Any] = {}
    pred, rec["duplicates"] = rs.tree_drop_duplicate_leaves(pred, duplicate_tolerance)
    pred, rec["snapped"] = rs.tree_snap_directions(pred, SNAP_ANGLE, SNAP_REFLECT_ANGLE)
    if mirror_planes and "fit_cloud" in c:
        pred, rec["mirror_planes"] = rs.tree_set_mirror_planes(pred, c["fit_cloud"], c["obb"])
    if tower_heights:
        pred, rec["tower_heights"] = rs.tree_set_tall_heights(pred)
    strip = c.get("strip")
    band = tuple(float(z) for z in c["piers_band"]) if "piers_band" in c else None
    # the sample's cells as the bindings take them, once
    strip_cells = np.asarray(strip, dtype=np.float32).ravel().tolist() if strip is not None else []
    cables = np.asarray(c["cables"], dtype=np.float32).ravel().tolist() if "cables" in c else None
    if deck_panels and strip_cells:
        pred, rec["deck_panels"] = rs.tree_set_deck_panels(
            pred,
            strip_cells,
            c["obb"],
            band=band if box_girder else None,
            cables=cables,
            cables_base=float(c.get("cables_base", 0.0)),
        )
    if cable_fans and cables is not None:
        pred, rec["cable_fans"] = rs.tree_set_cable_fans(
            pred,
            cables,
            c["cables_base"],
            strip_cells,
            c["obb"],
            cables_fine=(
                np.asarray(c["cables_fine"], dtype=np.float32).ravel().tolist() if "cables_fine" in c else None
            ),
        )
        if fan_planes and "fit_cloud" in c:
            pred, rec["fan_planes"] = rs.tree_set_fan_planes(pred, c["fit_cloud"], c["cables_base"], c["obb"])
        if tower_places:
            pred, rec["tower_places"] = rs.tree_set_tower_places(pred, rec["cable_fans"], c["obb"])
    if pier_rows and "piers" in c and cables is not None:
        under = (
            np.asarray(c["piers"], dtype=np.float32).ravel().tolist(),
            band,
            cables,
            c["cables_base"],
            c["obb"],
        )
        pred, rec["pier_rows"] = rs.tree_set_pier_rows(pred, *under)
        half_deck = (rec.get("deck_panels") or {}).get("half_deck_m") if abutment_deck_end else None
        pred, rec["abutment"] = rs.tree_set_abutment(pred, *under, half_deck_m=half_deck)
    pred, clamps = rs.tree_clamp_to_box(pred, c["obb"])
    rec["clamped"] = len(clamps)
    return pred, rec


def evaluate_samples(
    heads,
    samples: list[dict[str, Any]],
    *,
    batch: int = 16,
    surface_points: int = SURFACE_POINTS,
    max_components: int = 100000,
    duplicate_tolerance: float = 0.02,
    count_mode: str = "none",
    deck_panels: bool = True,
    cable_fans: bool = True,
    fit_evaluations: int = 10000,
    pier_rows: bool = True,
    box_girder: bool = True,
) -> dict[str, Any]:
    """Decodes every sample and aggregates the issue's metrics (see module docs);
    like recon, decoded leaves repeated at least 4 times in their split group within
    ``duplicate_tolerance`` keep one copy first (0 keeps all). With an encoder that
    also gives copy counts, ``count_mode`` says what decoding does with them
    (:data:`COUNT_MODES`). With ``deck_panels``, a sample with a deck strip has its
    panel row set to the panels the strip shows after the directions are snapped
    (``bridgerecon_rs.tree_set_deck_panels``, the deck ending inside the sample's
    box), as recon does with a given box: a sample's box is the true one. With
    ``cable_fans``, a sample with the points above its deck (``cables``) has its
    cable-stayed fans given the deck anchors those show, after the panels
    (``bridgerecon_rs.tree_set_cable_fans``), as recon does. With ``pier_rows``, a
    sample with the points under its deck (``piers``) has its row of auxiliary piers
    given the piers those show (``bridgerecon_rs.tree_set_pier_rows``) and its
    abutment the place where the deck ends (``bridgerecon_rs.tree_set_abutment``), as
    recon does; with ``box_girder`` (and the deck's panels) a box girder's segment is
    set to the deck's section the cloud shows and kept whole by the fit, as recon does.
    A sample with a ``fit_cloud`` (:func:`bridgerecon.data.add_fit_clouds`) also has the decoded tree's
    numbers fitted to it after the clamp, as recon does before its structure search
    (``bridgerecon_rs.tree_fit_to_points``, at most ``fit_evaluations`` evaluations,
    the ground left out, bounded by the sample's box): its Chamfer and counts are
    ``fitted``'s, beside the decoded tree's."""
    t0 = time.time()
    per: list[dict[str, Any]] = []
    for s in range(0, len(samples), batch):
        chunk = samples[s : s + batch]
        codes, *head_counts = heads("encoder", *encoder_inputs(chunk))
        trees = decode(
            heads, codes, counts=head_counts[0] if head_counts else None, count_mode=count_mode
        )
        for c, d in zip(chunk, trees):
            rec: dict[str, Any] = {
                "seed": c["seed"],
                "truncated": d["truncated"],
                "error": d["error"],
                "gt_components": c["components"],
            }
            if "attributes" in c and c["attributes"][0] >= 0:
                rec["family"] = data.ATTRIBUTES["family"][int(c["attributes"][0])]
            if d["root"] is not None:
                pred = json.dumps(d["root"])
                try:
                    pred, steps = set_rows(
                        pred,
                        c,
                        duplicate_tolerance=duplicate_tolerance,
                        deck_panels=deck_panels,
                        cable_fans=cable_fans,
                        pier_rows=pier_rows,
                        box_girder=box_girder,
                    )
                    rec.update(steps)
                    cmp = rs.tree_compare(pred, c["tree_json"])
                    st = rs.tree_stats(pred)
                    rec.update(
                        node_type_accuracy=cmp["node_type_accuracy"],
                        structure_match=bool(cmp["structure_match"]),
                        pred_components=cmp["pred_components"],
                        count_rel_error=cmp["component_count_rel_error"],
                        data_size=st["data_size"],
                    )
                    if st["components"] <= max_components:
                        with tempfile.TemporaryDirectory() as tmp:
                            a = _surface(pred, surface_points, 1, Path(tmp))
                            g = _surface(c["tree_json"], surface_points, 2, Path(tmp))
                            g2 = _surface(c["tree_json"], surface_points, 3, Path(tmp))
                        rec["chamfer_over_height"] = rs.chamfer(a, g)["chamfer"]
                        # the same metric between two samplings of the truth: its floor
                        rec["chamfer_floor"] = rs.chamfer(g2, g)["chamfer"]
                    if "fit_cloud" in c and st["components"] <= FIT_MAX_COMPONENTS:
                        rec["fit"] = _fitted(
                            pred,
                            c,
                            surface_points,
                            fit_evaluations,
                            max_components,
                            rows_read(rec),
                        )
                except (rs.BridgeReconError, ValueError) as e:  # recorded per bridge
                    rec["error"] = str(e)
            per.append(rec)
    ok = [r for r in per if r.get("node_type_accuracy") is not None]
    ch = [r["chamfer_over_height"] for r in ok if "chamfer_over_height" in r]
    n = max(len(per), 1)
    return {
        "bridges": len(per),
        "decoded": len(ok),
        "node_type_accuracy": float(np.mean([r["node_type_accuracy"] for r in ok])) if ok else 0.0,
        "exact_structure_rate": sum(r["structure_match"] for r in ok) / n,
        "component_count_within_2pct_rate": sum(abs(r["count_rel_error"]) <= 0.02 for r in ok) / n,
        "component_count_rel_error_median": float(
            np.median([abs(r["count_rel_error"]) for r in ok])
        )
        if ok
        else None,
        "chamfer_over_height_mean": float(np.mean(ch)) if ch else None,
        "chamfer_over_height_median": float(np.median(ch)) if ch else None,
        "chamfer_over_height_le_0.01_rate": sum(c <= 0.01 for c in ch) / n,
        "clamped_translations_mean": float(np.mean([r.get("clamped", 0) for r in ok]))
        if ok
        else 0.0,
        "duplicate_leaves_mean": float(np.mean([r.get("duplicates", 0) for r in ok]))
        if ok
        else 0.0,
        "chamfer_floor_mean": float(
            np.mean([r["chamfer_floor"] for r in ok if "chamfer_floor" in r])
        )
        if ch
        else None,
        "fitted": _fitted_summary(per, n),
        "deck_panels_set": sum(r.get("deck_panels") is not None for r in per),
        "cable_fans_set": sum(len(r.get("cable_fans") or []) for r in per),
        "pier_rows_set": sum(len(r.get("pier_rows") or []) for r in per),
        "abutments_set": sum(r.get("abutment") is not None for r in per),
        "surface_points": surface_points,
        "data_size_mean": float(np.mean([r["data_size"] for r in ok])) if ok else None,
        "truncated": sum(r["truncated"] for r in per),
        "errors": sum(r["error"] is not None for r in per),
        "box": "box networks are evaluated by bridgerecon.boxes.evaluate_boxes (metrics.box)",
        "seconds": time.time() - t0,
        "by_family": _by_family(per),
        "per_bridge": per,
    }


def _fitted(
    pred: str,
    c: dict[str, Any],
    surface_points: int,
    evaluations: int,
    max_components: int,
    keep: list[str] | None = None,
) -> dict[str, Any]:
    """One decoded tree fitted to its sample's ``fit_cloud`` and measured again; the
    rows at ``keep`` keep their counts and steps (:func:`read_rows`); with the sample's
    ``fit_views`` (its cameras), the surface the cameras cannot see counts at half weight
    (recon's ``ReconOptions::visibility``)."""
    t0 = time.time()
    fitted, rep = rs.tree_fit_to_points(
        pred,
        c["fit_cloud"],
        c["obb"],
        max_evaluations=evaluations,
        keep=keep or [],
        views=c.get("fit_views"),
    )
    out: dict[str, Any] = {"seconds": time.time() - t0, **rep}
    cmp = rs.tree_compare(fitted, c["tree_json"])
    out.update(
        pred_components=cmp["pred_components"],
        count_rel_error=cmp["component_count_rel_error"],
        structure_match=bool(cmp["structure_match"]),
    )
    if cmp["pred_components"] <= max_components:
        with tempfile.TemporaryDirectory() as tmp:
            a = _surface(fitted, surface_points, 1, Path(tmp))
            g = _surface(c["tree_json"], surface_points, 2, Path(tmp))
        out["chamfer_over_height"] = rs.chamfer(a, g)["chamfer"]
    return out


def read_rows(
    deck_panels: dict | None,
    cable_fans: list | None,
    pier_rows: list | None = None,
    abutment: dict | None = None,
    mirror_planes: list | None = None,
    tower_heights: list | None = None,
    tower_places: list | None = None,
) -> list[str]:
    """The paths of what the cloud gave its numbers (recon's ``read_rows``): the panel
    row, its hangers and its box girder's segment (``tree_set_deck_panels``' change), the cable fans
    (``tree_set_cable_fans``' changes), the row of piers (``tree_set_pier_rows``'
    change), the abutment (``tree_set_abutment``'s), the mirror planes
    (``tree_set_mirror_planes``'), the towers kept in height (``tree_set_tall_heights``',
    their paths with ``@z``) and along the bridge (``tree_set_tower_places``', their
    paths with ``@x``)."""
    rows = []
    if deck_panels:
        rows += [deck_panels["path"], *(h["path"] for h in deck_panels.get("hangers", []))]
        if deck_panels.get("segment"):
            rows.append(deck_panels["segment"]["path"])
    rows += [f["path"] for f in cable_fans or []]
    rows += [r["path"] for r in pier_rows or []]
    rows += [abutment["path"]] if abutment else []
    rows += [m["path"] for m in mirror_planes or []]
    rows += [t["path"] + "@z" for t in tower_heights or []]
    return rows + [t["path"] + "@x" for t in tower_places or []]


def rows_read(rec: dict[str, Any]) -> list[str]:
    """:func:`read_rows` of what :func:`set_rows` did (its record)."""
    return read_rows(
        rec.get("deck_panels"),
        rec.get("cable_fans"),
        rec.get("pier_rows"),
        rec.get("abutment"),
        rec.get("mirror_planes"),
        rec.get("tower_heights"),
        rec.get("tower_places"),
    )


def _fitted_summary(per: list[dict[str, Any]], n: int) -> dict[str, Any] | None:
    """The fitted trees' figures (:func:`_fitted`), over all ``n`` bridges; None
    without fits."""
    fits = [r["fit"] for r in per if "fit" in r]
    if not fits:
        return None
    ch = [f["chamfer_over_height"] for f in fits if "chamfer_over_height" in f]
    return {
        "bridges": len(fits),
        "chamfer_over_height_mean": float(np.mean(ch)) if ch else None,
        "chamfer_over_height_median": float(np.median(ch)) if ch else None,
        "chamfer_over_height_le_0.01_rate": sum(c <= 0.01 for c in ch) / n,
        "component_count_within_2pct_rate": sum(abs(f["count_rel_error"]) <= 0.02 for f in fits)
        / n,
        "component_count_rel_error_median": float(
            np.median([abs(f["count_rel_error"]) for f in fits])
        ),
        "evaluations_mean": float(np.mean([f["evaluations"] for f in fits])),
        "seconds": float(sum(f["seconds"] for f in fits)),
    }


def _by_family(per: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per generator family (the samples' ``attributes``): bridges, node accuracy,
    exact structure and count-within-2 % rates, truncated trees; where a model fails."""
    out: dict[str, dict[str, Any]] = {}
    for fam in data.ATTRIBUTES["family"]:
        rs_ = [r for r in per if r.get("family") == fam]
        if not rs_:
            continue
        ok = [r for r in rs_ if r.get("node_type_accuracy") is not None]
        out[fam] = {
            "bridges": len(rs_),
            "node_type_accuracy": float(np.mean([r["node_type_accuracy"] for r in ok]))
            if ok
            else 0.0,
            "exact_structure_rate": sum(r["structure_match"] for r in ok) / len(rs_),
            "component_count_within_2pct_rate": sum(
                abs(r["count_rel_error"]) <= 0.02 for r in ok
            )
            / len(rs_),
            "truncated": sum(r["truncated"] for r in rs_),
        }
    return out


def _test_split(cfg: Config, count: int | None, cache_dir=None) -> list[dict[str, Any]]:
    if count is not None:
        cfg.data.test_count = count
    return data.make_split(cfg, "test", cache_dir)


def split_samples(
    cfg: Config, split: str, count: int | None = None, cache_dir=None
) -> list[dict[str, Any]]:
    """The samples of the ``"test"`` split (its first ``count``) or the ``"val"`` split
    (its config's count), from ``cache_dir`` where cached."""
    if split == "test":
        return _test_split(cfg, count, cache_dir)
    if split == "val":
        return data.make_split(cfg, "val", cache_dir)
    raise ValueError(f"split: expected 'test' or 'val', got {split!r}")


def checkpoint_heads(path: str | Path) -> tuple[Config, TorchHeads]:
    """A training checkpoint's config and its networks as :class:`TorchHeads`."""
    from .config import config_from_dict
    from .models import BridgeNet

    ck = torch.load(path, weights_only=False)
    cfg = config_from_dict(ck["config"], str(path))
    model = BridgeNet(cfg.model)
    model.load_state_dict(ck["model"])
    return cfg, TorchHeads(model.eval())


def decoded(heads, samples: list[dict[str, Any]], batch: int = 16):
    """``(sample, decoded tree)`` for every sample (:func:`decode`, free decoding), in
    batches of ``batch``."""
    for s0 in range(0, len(samples), batch):
        chunk = samples[s0 : s0 + batch]
        codes, *_ = heads("encoder", *encoder_inputs(chunk))
        yield from zip(chunk, decode(heads, codes))


def decoded_fitted(heads, samples: list[dict[str, Any]], fit_evaluations: int = 10000):
    """``(sample, fitted tree JSON)`` for every sample whose tree decodes
    (:func:`decoded`): its rows set (:func:`set_rows`), then fitted to its ``fit_cloud``
    as the evaluation's ``--fit-points`` fits it (the rows read kept, the sample's
    cameras), for the benches that measure the fitted models."""
    for c, d in decoded(heads, samples):
        if d["root"] is None:
            continue
        pred, rec = set_rows(json.dumps(d["root"]), c)
        fitted, _ = rs.tree_fit_to_points(
            pred,
            c["fit_cloud"],
            c["obb"],
            max_evaluations=fit_evaluations,
            keep=rows_read(rec),
            views=c.get("fit_views"),
        )
        yield c, fitted


def evaluate_torch(
    model,
    cfg: Config,
    *,
    count: int | None = None,
    cache_dir=None,
    count_mode: str = "none",
    deck_panels: bool = True,
    cable_fans: bool = True,
    fit_points: int = 0,
    fit_evaluations: int = 10000,
    pier_rows: bool = True,
    split: str = "test",
    box_girder: bool = True,
    surface_points: int = SURFACE_POINTS,
) -> dict[str, Any]:
    """Test-split metrics of a torch model: free decoding (:func:`evaluate_samples`) plus
    the teacher-forced loss and node accuracy along the true trees; with
    ``fit_points`` > 0 also the decoded trees fitted to that many points of each
    sample's cloud (``fitted``); ``surface_points`` as :func:`evaluate_samples`
    takes it. ``split="val"``: the validation split instead (its
    config's count; ``count`` is the test split's)."""
    from .train import run_epoch

    samples = split_samples(cfg, split, count, cache_dir)
    if fit_points > 0:
        data.add_fit_clouds(samples, cfg, fit_points)
    m = evaluate_samples(
        TorchHeads(model),
        samples,
        count_mode=count_mode,
        deck_panels=deck_panels,
        cable_fans=cable_fans,
        fit_evaluations=fit_evaluations,
        pier_rows=pier_rows,
        box_girder=box_girder,
        surface_points=surface_points,
    )
    for s in samples:  # the cache's samples stay as they were
        s.pop("fit_cloud", None)
    tf = run_epoch(model, samples, cfg, None, list(range(len(samples))))
    m["teacher_forced"] = tf
    return m


def evaluate_bundle(
    bundle: str | Path,
    cfg: Config,
    *,
    count: int | None = None,
    deck_panels: bool = True,
    cable_fans: bool = True,
    fit_points: int = 0,
    fit_evaluations: int = 10000,
    pier_rows: bool = True,
    box_girder: bool = True,
    surface_points: int = SURFACE_POINTS,
) -> dict[str, Any]:
    """Test-split metrics of a bundle, run in onnxruntime (``fit_points`` as in
    :func:`evaluate_torch`)."""
    samples = _test_split(cfg, count)
    if fit_points > 0:
        data.add_fit_clouds(samples, cfg, fit_points)
    return evaluate_samples(
        OrtHeads(bundle),
        samples,
        deck_panels=deck_panels,
        cable_fans=cable_fans,
        fit_evaluations=fit_evaluations,
        pier_rows=pier_rows,
        box_girder=box_girder,
        surface_points=surface_points,
    )
