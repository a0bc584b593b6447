"""ONNX export of every network separately into a model bundle (docs/model-bundle.md).

Each network is exported with a dynamic first axis (batch B or node count N); the
encoder also has dynamic view count V and point count P. ``check_parity`` runs every
exported file in onnxruntime against torch on random inputs.
"""

from __future__ import annotations

import hashlib
import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from .config import Config
from .models import (
    NETWORK_NAMES,
    NUM_PROBES,
    PROFILE_CHANNELS,
    PROFILE_LENGTH,
    STRIP_CHANNELS,
    STRIP_LENGTH,
    BridgeNet,
)

#: (input names, output names) of each network, as in docs/model-bundle.md.
SIGNATURES: dict[str, tuple[list[str], list[str]]] = {
    "obb_bird": (["bird"], ["obb_xy"]),
    "obb_front": (["front"], ["obb_z"]),
    "encoder": (["views", "points"], ["code"]),
    "node_cls": (["code"], ["logits"]),
    "split": (["code"], ["left", "right"]),
    "similar": (["code"], ["child", "params"]),
    "shape_cls": (["code"], ["logits"]),
    "cuboid": (["code"], ["params"]),
    "cylinder": (["code"], ["params"]),
    "irregular": (["code"], ["box", "occupancy"]),
}


def signature(name: str, cfg: Config) -> tuple[list[str], list[str]]:
    """(input names, output names) of a network of ``cfg``: the encoder of a config
    with probes (``model.probe_points`` > 0) has the inputs ``probes`` and ``profile``,
    and ``strip`` after them with ``model.deck_strip``."""
    ins, outs = SIGNATURES[name]
    if name == "encoder" and cfg.model.probe_points > 0:
        ins = [*ins, "probes", "profile"]
        if cfg.model.deck_strip:
            ins.append("strip")
    if name == "node_cls" and cfg.model.node_cls_root:
        ins = [*ins, "root"]
    return ins, outs


def example_inputs(
    name: str,
    cfg: Config,
    batch: int = 2,
    views: int | None = None,
    points: int | None = None,
    seed: int = 0,
) -> tuple[torch.Tensor, ...]:
    """Random float32 inputs of a network (views/masks in [0, 1], points in [-1, 1])."""
    g = torch.Generator().manual_seed(seed)
    m = cfg.model
    if name in ("obb_bird", "obb_front"):
        return (torch.rand(batch, m.bird_channels, m.bird_size, m.bird_size, generator=g),)
    if name == "encoder":
        v = views or m.num_views
        p = points or m.num_points
        out = (
            torch.rand(batch, v, 2, m.view_size, m.view_size, generator=g),
            torch.rand(batch, p, 3, generator=g) * 2 - 1,
        )
        if m.probe_points > 0:
            n = m.probe_points if points is None else max(points // 4, 1)
            out += (
                torch.rand(batch, NUM_PROBES, n, 3, generator=g) * 2 - 1,
                torch.rand(batch, PROFILE_CHANNELS, PROFILE_LENGTH, generator=g),
            )
            if m.deck_strip:
                out += (torch.rand(batch, STRIP_CHANNELS, STRIP_LENGTH, generator=g),)
        return out
    if name == "node_cls" and m.node_cls_root:
        return (
            torch.randn(batch, m.code_dim, generator=g),
            torch.randn(batch, m.code_dim, generator=g),
        )
    return (torch.randn(batch, m.code_dim, generator=g),)


def _dynamic_axes(name: str, cfg: Config) -> dict[str, dict[int, str]]:
    ins, outs = signature(name, cfg)
    axes: dict[str, dict[int, str]] = {n: {0: "N"} for n in ins + outs}
    if name == "encoder":
        axes = {"views": {0: "B", 1: "V"}, "points": {0: "B", 1: "P"}, "code": {0: "B"}}
        if "probes" in ins:
            axes["probes"] = {0: "B", 2: "Q"}
            axes["profile"] = {0: "B"}
        if "strip" in ins:
            axes["strip"] = {0: "B"}
    elif name in ("obb_bird", "obb_front"):
        axes = {n: {0: "B"} for n in ins + outs}
    return axes


def export_network(net: nn.Module, name: str, cfg: Config, path: str | Path) -> None:
    """Exports one network (in eval mode) to ``path`` (opset 17)."""
    net.eval()
    ins, outs = signature(name, cfg)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation notice
        torch.onnx.export(
            net,
            example_inputs(name, cfg),
            str(path),
            input_names=ins,
            output_names=outs,
            dynamic_axes=_dynamic_axes(name, cfg),
            opset_version=17,
            dynamo=False,
        )


def sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def export_bundle(
    model: BridgeNet,
    cfg: Config,
    out: str | Path,
    *,
    name: str | None = None,
    networks: list[str] | None = None,
    training_data: dict[str, Any] | None = None,
    metrics: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Writes ``out/<network>.onnx`` for each of ``networks`` (default: all but the
    untrained box networks) and ``out/manifest.json``; returns the manifest."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    nets = networks if networks is not None else NETWORK_NAMES[2:]
    entries: dict[str, Any] = {}
    for n in nets:
        f = out / f"{n}.onnx"
        export_network(getattr(model, n), n, cfg, f)
        entries[n] = {"file": f.name, "sha256": sha256(f)}
    m = cfg.model
    manifest = {
        "format": "bridgerecon-model",
        "version": 1,
        "name": name or out.name,
        "config": cfg.to_dict(),
        "inputs": {
            "view_size": m.view_size,
            "num_views": m.num_views,
            "num_points": m.num_points,
            "bird_size": m.bird_size,
            "bird_channels": m.bird_channels,
            "code_dim": m.code_dim,
            "occupancy_resolution": m.occupancy_resolution,
            **({"probe_points": m.probe_points} if m.probe_points > 0 else {}),
            **({"deck_strip": True} if m.probe_points > 0 and m.deck_strip else {}),
            **({"node_cls_root": True} if m.node_cls_root else {}),
        },
        "normalisation": {
            "points": "bridge-local normalised frame (DESIGN.md)",
            "views": "grey/255 and mask in (0,1)",
            **(
                {
                    "probes": "roi probe_points(local points, obb, n, seed) at PROBE_POSITIONS",
                    "profile": "roi profile_view(local points, obb)",
                    **({"strip": "roi deck_strip(local points, obb)"} if m.deck_strip else {}),
                }
                if m.probe_points > 0
                else {}
            ),
        },
        "networks": entries,
        "training_data": training_data
        or {
            "generator": "bridgerecon-synth",
            "preset": cfg.data.preset,
            "seed": cfg.data.seed,
            "count": cfg.data.train_count,
        },
        "metrics": {"test": metrics or {}},
    }
    if "obb_bird" in entries or "obb_front" in entries:
        manifest["normalisation"]["box_views"] = {
            "sphere_k": cfg.box.sphere_k if hasattr(cfg, "box") else 2.0,
            "bird": "roi bird_view(points, S, S, sphere=sphere_filter(points, k=sphere_k), "
            "height_channel=True): channels density, height",
            "front": "roi front_view(points, footprint, S, S, height_channel=True)",
            "obb_xy": "tx, ty fractions of the bird view's width W = S * pixel_size from "
            "its top-left corner (ty downwards), rz radians, dx, dy fractions of W",
            "obb_z": "tz, dz fractions of the front view's height H = S * pixel_size, tz "
            "from its bottom (origin z - H)",
        }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def check_parity(
    model: BridgeNet,
    cfg: Config,
    bundle: str | Path,
    seed: int = 1,
    networks: list[str] | None = None,
) -> dict[str, float]:
    """Max |onnxruntime − torch| per network and output on fresh random inputs (a batch
    of 3; for the encoder also a different V and P than exported with); of every
    network of the bundle, or of ``networks``."""
    import onnxruntime as ort

    bundle = Path(bundle)
    man = json.loads((bundle / "manifest.json").read_text())
    diffs: dict[str, float] = {}
    for n, e in man["networks"].items():
        if networks is not None and n not in networks:
            continue
        sess = ort.InferenceSession(str(bundle / e["file"]), providers=["CPUExecutionProvider"])
        net = getattr(model, n).eval()
        cases = [example_inputs(n, cfg, batch=3, seed=seed)]
        if n == "encoder":
            cases.append(
                example_inputs(
                    n,
                    cfg,
                    batch=1,
                    views=cfg.model.num_views + 2,
                    points=cfg.model.num_points // 2 + 1,
                    seed=seed + 1,
                )
            )
        ins, outs = signature(n, cfg)
        for inp in cases:
            with torch.no_grad():
                ref = net(*inp)
            ref = ref if isinstance(ref, tuple) else (ref,)
            got = sess.run(outs, {k: v.numpy() for k, v in zip(ins, inp)})
            for o, r, g in zip(outs, ref, got):
                if tuple(r.shape) != tuple(g.shape):
                    raise AssertionError(f"{n}.{o}: shape {g.shape} != torch {tuple(r.shape)}")
                d = float(np.max(np.abs(r.numpy() - g))) if g.size else 0.0
                diffs[f"{n}.{o}"] = max(diffs.get(f"{n}.{o}", 0.0), d)
    return diffs


def _graph_ops(model: Any) -> list[Any]:
    """The nodes of an ONNX graph but its Identity nodes (the exporter adds those where
    two parameters hold equal values and it keeps one initializer for both)."""
    return [x for x in model.graph.node if x.op_type != "Identity"]


def _float_tensors(model: Any) -> dict[tuple[int, int] | str, np.ndarray]:
    """The float tensors the nodes of an ONNX graph read, keyed by (node index, input
    slot) among :func:`_graph_ops`: initializers (through any Identity node) and
    Constant nodes' values."""
    from onnx import numpy_helper

    g = model.graph
    inits = {t.name: t for t in g.initializer}
    alias = {x.output[0]: x.input[0] for x in g.node if x.op_type == "Identity"}
    out: dict[tuple[int, int] | str, np.ndarray] = {}
    for i, node in enumerate(_graph_ops(model)):
        if node.op_type == "Constant":
            for att in node.attribute:
                if att.name == "value":
                    a = numpy_helper.to_array(att.t)
                    if a.dtype.kind == "f":
                        out[f"const:{i}"] = a
        for j, name in enumerate(node.input):
            while name in alias:
                name = alias[name]
            if name in inits:
                a = numpy_helper.to_array(inits[name])
                if a.dtype.kind == "f":
                    out[(i, j)] = a
    return out


def load_bundle(
    bundle: str | Path, networks: list[str] | None = None, tol: float = 1e-4
) -> tuple[BridgeNet, Config, dict[str, float]]:
    """The torch model of a bundle's networks, read back from its ONNX files, so a
    shipped bundle (which carries no torch checkpoint) can be fine-tuned or evaluated
    in torch. ``networks`` defaults to the tree networks (the box networks are copied
    between bundles as files: ``bundle --box-from``).

    The ONNX exporter renames and transposes weights it folds (a Linear over points
    becomes a MatMul with the weight transposed), so the correspondence is found, not
    assumed: this code's model of the manifest's config, its parameters filled with
    distinct random values, is exported the same way, and each parameter is located
    among that export's tensors (as stored, reshaped, or transposed); the bundle's
    tensor at the same place of the same graph is the parameter's value. Returns
    (model, config, the max |onnxruntime − torch| of each output by ``check_parity``);
    raises ``ValueError`` naming the network and parameter when a graph differs from
    this code's or a parameter is not found, and when the parity is over ``tol``."""
    import tempfile

    import onnx

    from .config import config_from_dict

    bundle = Path(bundle)
    mpath = bundle / "manifest.json"
    if not mpath.exists():
        raise ValueError(f"{mpath}: no such file (a model bundle folder has a manifest.json)")
    man = json.loads(mpath.read_text())
    cfg = config_from_dict(man.get("config", {}), str(mpath))
    model = BridgeNet(cfg.model).eval()
    names = networks if networks is not None else NETWORK_NAMES[2:]
    g = torch.Generator().manual_seed(0)
    with tempfile.TemporaryDirectory() as tmp:
        for n in names:
            e = man.get("networks", {}).get(n)
            if e is None:
                raise ValueError(f"{mpath}: has no network {n!r}")
            path = bundle / e["file"]
            if sha256(path) != e["sha256"]:
                raise ValueError(f"{path}: sha256 differs from {mpath}'s")
            net = getattr(model, n)
            # the trained tensors: the parameters and the batch norms' statistics (the
            # node classifier's input standardisation, model.node_cls_norm)
            params = dict(net.named_parameters()) | {
                k: b for k, b in net.named_buffers() if k.endswith(("running_mean", "running_var"))
            }
            with torch.no_grad():
                for k, p in params.items():
                    r = torch.randn(p.shape, generator=g)
                    p.copy_(r.abs() + 0.5 if k.endswith("running_var") else r)
            probe = Path(tmp) / f"{n}.onnx"
            export_network(net, n, cfg, probe)
            ours, theirs = onnx.load(str(probe)), onnx.load(str(path))
            ops = [x.op_type for x in _graph_ops(ours)]
            if ops != [x.op_type for x in _graph_ops(theirs)]:
                raise ValueError(
                    f"{path}: its graph ({len(_graph_ops(theirs))} nodes) is not the one this "
                    f"code exports for {n} of the manifest's config ({len(ops)} nodes): "
                    "exported by another version of the model code or of torch"
                )
            mine, got = _float_tensors(ours), _float_tensors(theirs)
            state: dict[str, torch.Tensor] = {}
            for pname, p in params.items():
                v = p.detach().numpy()
                for key, a in mine.items():
                    if a.size != v.size or key not in got or got[key].shape != a.shape:
                        continue
                    if np.array_equal(a.reshape(v.shape), v):
                        state[pname] = torch.from_numpy(got[key].reshape(v.shape).copy())
                        break
                    if a.ndim == 2 and v.ndim == 2 and np.array_equal(a.T, v):
                        state[pname] = torch.from_numpy(got[key].T.copy())
                        break
                else:
                    raise ValueError(f"{path}: parameter {n}.{pname} is not among its tensors")
            # the other buffers (SimilarHead.scale) are this code's constants, not
            # trained: they keep their values, and the parity check below would see one
            # that differs
            net.load_state_dict(state, strict=False)
    diffs = check_parity(model, cfg, bundle, networks=names)
    worst = max(diffs, key=diffs.get)
    if diffs[worst] > tol:
        raise ValueError(
            f"{bundle}: read back, {worst} differs from onnxruntime by {diffs[worst]:.2e}"
        )
    return model, cfg, diffs


def bundle_checkpoint(bundle: str | Path) -> tuple[dict[str, Any], dict[str, float]]:
    """:func:`load_bundle` as a training checkpoint (``model``, ``config``, ``epoch``
    None, ``bundle``; the box networks in it are fresh: ``bundle --box-from`` copies a
    bundle's) and the parity it was read back with."""
    model, cfg, diffs = load_bundle(bundle)
    ck = {"model": model.state_dict(), "config": cfg.to_dict(), "epoch": None}
    ck["bundle"] = str(bundle)
    return ck, diffs
