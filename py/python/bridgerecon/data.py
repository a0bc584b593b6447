"""Training data from ``bridgerecon_rs`` (every geometric step is a Rust call).

A *sample* is a dict:

* ``views`` (V, 2, S, S) uint8 — grey render and re-projected mask (0/255) of each view;
* ``points`` (P, 3) float32 — bridge-local normalised frame (OBB centre, OBB height 1);
* ``tree`` — the ground-truth tree in level order (:func:`flatten_targets`);
* ``obb`` (7,) float64, ``tree_json`` (str), ``components`` (int), ``seed`` (int);
* ``attributes`` (:func:`attribute_targets`), ``counts`` (:func:`count_targets`);
* with probes: ``probes``, ``profile`` and, with the deck strip, ``strip``.

Splits are disjoint seed ranges (:func:`split_seeds`); the test split is never trained on.
"""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import bridgerecon_rs as rs
import numpy as np
import torch

from .config import Config

SPLIT_OFFSET = {"train": 0, "val": 1_000_000, "test": 2_000_000}

#: The generator's discrete parameters that decide a tree's structure, and their
#: classes: the targets of the attribute head (training only, ``loss.attributes``).
#: With these as the root code's only input the decoder reaches 0.98 node accuracy
#: (600 bridges, teacher forced); from the views and points it reached 0.90.
ATTRIBUTES: dict[str, list[Any]] = {
    "family": ["cable_stayed_truss", "cable_stayed_box", "suspension_truss", "suspension_box"],
    "towers": [1, 2, 3],
    "cable_planes": [1, 2, 3],
    "truss_type": ["warren", "pratt", "k"],
    "verticals": [False, True],
    "top_bracing": [False, True],
    "aux_piers": [0, 1, 2, 3, 4, 5, 6],
    "arrangement": ["fan", "semi_fan", "harp"],
}


#: Attributes that shape nothing in some families (no label there): the truss's only
#: in truss decks, the cable planes' and arrangement's only in cable-stayed bridges.
TRUSS_ONLY = ("truss_type", "verticals", "top_bracing")
CABLE_STAYED_ONLY = ("cable_planes", "arrangement")


def attribute_targets(params_json: str) -> np.ndarray:
    """(len(ATTRIBUTES),) int64 class indices of a bridge's ``params_json``; -1 where
    the value is not a listed class (aux_piers above 6 count as 6) or shapes nothing in
    the bridge's family (:data:`TRUSS_ONLY`, :data:`CABLE_STAYED_ONLY`)."""
    p = json.loads(params_json)
    fam = str(p.get("family", ""))
    out = np.full(len(ATTRIBUTES), -1, dtype=np.int64)
    for k, (name, classes) in enumerate(ATTRIBUTES.items()):
        if name in TRUSS_ONLY and not fam.endswith("truss"):
            continue
        if name in CABLE_STAYED_ONLY and not fam.startswith("cable_stayed"):
            continue
        v = p.get(name)
        if name == "aux_piers" and isinstance(v, int):
            v = min(v, classes[-1])
        if v in classes:
            out[k] = classes.index(v)
    return out


#: The copy counts the attribute head regresses (model.attribute_counts): the copies of
#: the tree's first translate-1D in pre-order (the deck's panel row: synth's
#: ``panels_per_half``) and of its first translate-2D (a cable family: the cables per
#: side of a tower and plane, the hangers of a suspension bridge).
COUNTS = ("panels_per_half", "cable_family")


def count_targets(tree_json: str) -> np.ndarray:
    """(len(COUNTS),) float32 natural logs of a ground-truth tree's copy counts
    (:data:`COUNTS`); NaN where the tree has no such node."""
    first: dict[str, int] = {}
    stack = [json.loads(tree_json)["root"]]
    while stack:
        n = stack.pop()
        if n[0] == "similar":
            first.setdefault(str(n[2].get("type")), int(n[2].get("count", 0)))
            stack.append(n[1])
        elif n[0] == "split":
            stack += [n[2], n[1]]  # pre-order: the first child first
    out = np.full(len(COUNTS), np.nan, dtype=np.float32)
    for k, kind in enumerate(("translate1d", "translate2d")):
        if first.get(kind, 0) >= 1:
            out[k] = np.log(first[kind])
    return out


def split_seeds(cfg: Config, split: str) -> list[int]:
    """Sample seeds of ``split`` ("train" | "val" | "test"): disjoint ranges."""
    count = {"train": cfg.data.train_count, "val": cfg.data.val_count, "test": cfg.data.test_count}[
        split
    ]
    base = cfg.data.seed + SPLIT_OFFSET[split]
    return [base + i for i in range(count)]


def node_at(root: Any, path: str) -> Any:
    """The JSON node at a tree path ("/", "/0/s/1": split child 0/1, similar child s)."""
    node = root
    for part in [p for p in path.split("/") if p]:
        if part == "s":
            node = node[1]
        else:
            node = node[1 + int(part)]
    return node


def flatten_targets(tree_json: str, resolution: int) -> dict[str, Any]:
    """The teacher-forcing targets of a tree (``rs.tree_flatten``'s level order):
    ``type`` (n,) int64, ``children`` list of lists, ``similar`` (n, 16) float32 (zeros
    where not similar), ``shape_kind`` (n,) int64 (-1 where not a shape), ``shape_vec``
    (n, 8) float32 (8 / 7 / 6 leading floats used), ``occupancy`` {index: (R, R, R)
    float32 [z][y][x]} for irregular shapes, ``paths`` list of tree paths."""
    flat = rs.tree_flatten(tree_json)
    n = len(flat)
    types = np.array([f["type"] for f in flat], dtype=np.int64)
    sim = np.zeros((n, 16), dtype=np.float32)
    kind = np.full(n, -1, dtype=np.int64)
    vec = np.zeros((n, 8), dtype=np.float32)
    occ: dict[int, np.ndarray] = {}
    root = None
    for i, f in enumerate(flat):
        if f["type"] == 1:
            sim[i] = f["similar"]
        elif f["type"] == 2:
            kind[i] = f["shape_kind"]
            v = np.asarray(f["shape_vec"], dtype=np.float32)
            vec[i, : len(v)] = v
            if f["shape_kind"] == 2:
                if root is None:
                    root = rs.tree_from_json(tree_json)["root"]
                shape = node_at(root, f["path"])[1]
                nx, ny, nz = shape["resolution"]
                if (nx, ny, nz) != (resolution,) * 3:
                    raise ValueError(
                        f"irregular at {f['path']}: resolution {[nx, ny, nz]}, "
                        f"the model wants {resolution}³ (data.tower_resolution)"
                    )
                occ[i] = np.asarray(shape["occupancy"], dtype=np.float32).reshape(nz, ny, nx)
    return {
        "type": types,
        "children": [list(f["children"]) for f in flat],
        "similar": sim,
        "shape_kind": kind,
        "shape_vec": vec,
        "occupancy": occ,
        "paths": [f["path"] for f in flat],
    }


def make_sample(seed: int, cfg: Config, cables: bool = False) -> dict[str, Any] | None:
    """One sample, generated in memory by ``rs.synth_training_sample``; None when its
    tree cannot be read back (``rs.FormatError``: trees nested deeper than the tree
    reader's JSON recursion limit of 128 occur in the long truss families). With
    ``cables`` it also has ``cables`` (2, 12, 2048), ``cables_fine`` (2, 48, 2048: the
    same points in quarter-metre rows) and ``cables_base``, the points
    above its deck (``rs.deck_cables``; what the evaluation reads the cable fans'
    anchors from, as recon does from its cloud; the networks do not see them), and
    ``piers`` (12, 2048) and ``piers_band``, the points under and in its deck's band
    (``rs.deck_piers``; what the evaluation reads the auxiliary piers from)."""
    m = cfg.model
    d = rs.synth_training_sample(
        seed,
        size=m.view_size,
        views=(m.num_views, m.num_views),
        points=(m.num_points, m.num_points),
        dense_samples=cfg.data.dense_samples,
        tower_resolution=m.occupancy_resolution,
        preset=cfg.data.preset,
        probe_points=m.probe_points,
        deck_strip=bool(m.deck_strip and m.probe_points > 0),
        deck_cables=cables,
        deck_piers=cables,
    )
    views = np.stack([d["grey"], d["mask"]], axis=1)  # (V, 2, S, S) uint8
    try:
        tree = flatten_targets(d["tree_json"], m.occupancy_resolution)
    except rs.FormatError:
        return None
    out = {
        "views": views,
        "points": np.asarray(d["points"], dtype=np.float32),
        "tree": tree,
        "obb": np.asarray(d["obb"]),
        "tree_json": d["tree_json"],
        "components": int(d["components"]),
        "seed": seed,
        "attributes": attribute_targets(d["params_json"]),
        "counts": count_targets(d["tree_json"]),
    }
    if m.probe_points > 0:
        out["probes"] = np.asarray(d["probes"], dtype=np.float32)
        out["profile"] = np.asarray(d["profile"], dtype=np.float32)
        if "strip" in d:
            out["strip"] = np.asarray(d["strip"], dtype=np.float32)
    if cables:
        out["cables"] = np.asarray(d["cables"], dtype=np.float32)
        out["cables_fine"] = np.asarray(d["cables_fine"], dtype=np.float32)
        out["cables_base"] = float(d["cables_base"])
        out["piers"] = np.asarray(d["piers"], dtype=np.float32)
        out["piers_band"] = np.asarray(d["piers_band"], dtype=np.float64)
    return out


def fit_cloud(seed: int, cfg: Config, n: int) -> np.ndarray:
    """``n`` points of sample ``seed``'s dense cloud (cropped by its true box,
    bridge-local frame, float32; the same cloud ``make_sample``'s points are drawn from,
    drawn again at ``n``): what the evaluation fits a decoded tree to, as recon fits
    to its cropped cloud (the networks see ``cfg.model.num_points`` of them)."""
    return fit_cloud_and_views(seed, cfg, n)[0]


#: The keys of a sample's cameras (``synth_training_sample``'s), what
#: ``tree_fit_to_points``' ``views=`` reads.
VIEW_KEYS = ("qvec", "tvec", "camera_model", "camera_params", "width", "height")


def fit_cloud_and_views(seed: int, cfg: Config, n: int) -> tuple[np.ndarray, dict[str, Any]]:
    """:func:`fit_cloud` and the cameras its cloud was seen from (world frame,
    :data:`VIEW_KEYS`)."""
    m = cfg.model
    d = rs.synth_training_sample(
        seed,
        size=m.view_size,
        views=(m.num_views, m.num_views),
        points=(n, n),
        dense_samples=cfg.data.dense_samples,
        tower_resolution=m.occupancy_resolution,
        preset=cfg.data.preset,
    )
    return np.asarray(d["points"], dtype=np.float32), {k: d[k] for k in VIEW_KEYS}


def add_fit_clouds(samples: list[dict[str, Any]], cfg: Config, n: int) -> None:
    """Gives every sample its ``fit_cloud`` (:func:`fit_cloud`, ``n`` points) and
    ``fit_views``, the cameras it was seen from (:func:`fit_cloud_and_views`)."""
    with ThreadPoolExecutor(max_workers=2) as ex:  # the Rust call releases the GIL
        clouds = list(ex.map(lambda s: fit_cloud_and_views(s["seed"], cfg, n), samples))
    for s, (c, v) in zip(samples, clouds):
        s["fit_cloud"] = c
        s["fit_views"] = v


#: The splits whose samples carry the points above their decks (``make_sample``'s
#: ``cables``): the ones evaluated.
CABLE_SPLITS = ("val", "test")


def make_split(
    cfg: Config, split: str, cache_dir: str | Path | None = None, progress: bool = False
) -> list[dict[str, Any]]:
    """All samples of a split, cached as ``<cache_dir>/<split>.pt`` when a folder is
    given (the cache key is the data config and the model's input sizes). The
    :data:`CABLE_SPLITS` have their ``cables`` and ``piers`` too (added to a cache
    written before they existed, the samples' other fields checked to be the same
    bytes)."""
    seeds = split_seeds(cfg, split)
    cables = split in CABLE_SPLITS
    key = json.dumps(
        {
            "data": cfg.to_dict()["data"],
            "view_size": cfg.model.view_size,
            "num_views": cfg.model.num_views,
            "num_points": cfg.model.num_points,
            "res": cfg.model.occupancy_resolution,
            "split": split,
            # absent when 0, so the caches written before probes existed stay valid
            **({"probes+profile": cfg.model.probe_points} if cfg.model.probe_points else {}),
            **({"deck_strip": 1} if cfg.model.probe_points and cfg.model.deck_strip else {}),
        },
        sort_keys=True,
    )
    path = Path(cache_dir) / f"{split}.pt" if cache_dir else None
    if path is not None and path.exists():
        blob = torch.load(path, weights_only=False)
        if blob.get("key") == key:
            for sample in blob["samples"]:  # cached before the counts existed
                if "counts" not in sample:
                    sample["counts"] = count_targets(sample["tree_json"])
            missing = [s for s in blob["samples"] if cables and not ("piers" in s and "cables_fine" in s)]
            if missing:  # cached before the cables (the piers, the fine rows) existed
                with ThreadPoolExecutor(max_workers=2) as ex:
                    fresh = list(ex.map(lambda s: make_sample(s["seed"], cfg, True), missing))
                for old, new in zip(missing, fresh):
                    if new is None or not np.array_equal(new["points"], old["points"]):
                        raise ValueError(
                            f"{path}: sample {old['seed']} no longer generates the cached "
                            "points; delete the cache to make it again"
                        )
                    for k in ("cables", "cables_fine", "cables_base", "piers", "piers_band"):
                        old[k] = new[k]
                tmp = path.with_suffix(".tmp")
                torch.save(blob, tmp)
                tmp.replace(path)
            return blob["samples"]
    it = seeds
    with ThreadPoolExecutor(max_workers=2) as ex:  # the Rust call releases the GIL
        results = ex.map(lambda s: make_sample(s, cfg, cables), it)
        if progress:
            from tqdm import tqdm

            results = tqdm(results, total=len(seeds), desc=f"data {split}", leave=False)
        samples = [r for r in results if r is not None]
    if len(samples) < len(seeds):
        import warnings

        warnings.warn(
            f"{split}: skipped {len(seeds) - len(samples)} of {len(seeds)} samples "
            "whose tree the tree reader refuses (JSON nesting > 128)",
            stacklevel=2,
        )
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        torch.save({"key": key, "samples": samples}, tmp)
        tmp.replace(path)
    return samples


def collate(samples: list[dict[str, Any]]) -> dict[str, Any]:
    """Stacks a batch: ``views`` (B, V, 2, S, S) float32 in [0, 1] (grey/255, mask/255),
    ``points`` (B, P, 3) float32, ``probes`` (B, 4, n, 3) and ``profile`` (B, 32, 64)
    float32 when the samples have them, ``strip`` (B, 96, 512) too when they have it,
    ``trees`` the list of target trees."""
    views = torch.from_numpy(np.stack([s["views"] for s in samples])).float() / 255.0
    points = torch.from_numpy(np.stack([s["points"] for s in samples]))
    out = {"views": views, "points": points, "trees": [s["tree"] for s in samples]}
    if all("attributes" in s for s in samples):
        out["attributes"] = torch.from_numpy(np.stack([s["attributes"] for s in samples]))
    if all("counts" in s for s in samples):
        out["counts"] = torch.from_numpy(np.stack([s["counts"] for s in samples]))
    if "probes" in samples[0]:
        out["probes"] = torch.from_numpy(np.stack([s["probes"] for s in samples]))
        out["profile"] = torch.from_numpy(np.stack([s["profile"] for s in samples]))
    if "strip" in samples[0]:
        out["strip"] = torch.from_numpy(np.stack([s["strip"] for s in samples]))
    return out
