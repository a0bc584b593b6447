#!/usr/bin/env python3
"""Writes a small random-weight model bundle that follows docs/model-bundle.md.

For tests only: the networks have the contract's inputs and outputs (dynamic batch
axis, float32) and seeded random weights, built with ``onnx.helper`` (no torch). The
outputs are biased towards sensible values (boxes near the view centre, positive
sizes, small copy counts) so a reconstruction with this bundle runs end to end; the
shapes it produces mean nothing.

    python tests/make_bundle.py --out /tmp/bundle [--seed 0] [--view-size 32]
        [--num-points 256] [--code-dim 128] [--occupancy-resolution 8] [--no-box]

Importable: ``make_bundle(out, seed=0, ...)`` returns the manifest dict.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

OPSET = 17


class _Graph:
    def __init__(self, rng: np.random.Generator):
        self.rng = rng
        self.nodes: list = []
        self.inits: list = []
        self.n = 0

    def const(self, arr: np.ndarray, name: str | None = None) -> str:
        self.n += 1
        name = name or f"c{self.n}"
        self.inits.append(numpy_helper.from_array(np.asarray(arr, dtype=np.float32), name))
        return name

    def const_i64(self, arr) -> str:
        self.n += 1
        name = f"i{self.n}"
        self.inits.append(numpy_helper.from_array(np.asarray(arr, dtype=np.int64), name))
        return name

    def op(self, kind: str, inputs: list[str], out: str | None = None, **attrs) -> str:
        self.n += 1
        out = out or f"t{self.n}"
        self.nodes.append(helper.make_node(kind, inputs, [out], **attrs))
        return out

    def linear(self, x: str, din: int, dout: int, scale: float, bias, out: str | None = None) -> str:
        w = self.const(self.rng.normal(0.0, scale / np.sqrt(din), size=(din, dout)))
        b = self.const(np.broadcast_to(np.asarray(bias, dtype=np.float32), (dout,)).copy())
        return self.op("Add", [self.op("MatMul", [x, w]), b], out)

    def affine_sigmoid(self, x: str, din: int, lo, hi, out: str) -> str:
        """lo + (hi - lo) * sigmoid(x W): values in (lo, hi), near the middle."""
        lo = np.asarray(lo, dtype=np.float32)
        hi = np.asarray(hi, dtype=np.float32)
        s = self.op("Sigmoid", [self.linear(x, din, lo.size, 0.5, 0.0)])
        return self.op("Add", [self.op("Mul", [s, self.const(hi - lo)]), self.const(lo)], out)

    def model(self, name: str, inputs, outputs) -> onnx.ModelProto:
        g = helper.make_graph(self.nodes, name, inputs, outputs, self.inits)
        m = helper.make_model(g, opset_imports=[helper.make_opsetid("", OPSET)])
        m.ir_version = 8
        onnx.checker.check_model(m)
        return m


def _f(name: str, dims) -> onnx.ValueInfoProto:
    return helper.make_tensor_value_info(name, TensorProto.FLOAT, dims)


def _head(rng, d: int, name: str, build) -> onnx.ModelProto:
    g = _Graph(rng)
    outputs = build(g)
    return g.model(name, [_f("code", ["N", d])], outputs)


def build_networks(inp: dict, seed: int, box: bool) -> dict[str, onnx.ModelProto]:
    rng = np.random.default_rng(seed)
    d = inp["code_dim"]
    s = inp["view_size"]
    c = inp["bird_channels"]
    bs = inp["bird_size"]
    r = inp["occupancy_resolution"]
    nets: dict[str, onnx.ModelProto] = {}

    if box:
        g = _Graph(rng)
        pooled = g.op("ReduceMean", ["bird"], axes=[2, 3], keepdims=0)
        g.affine_sigmoid(pooled, c, [0.45, 0.45, -0.05, 0.75, 0.30], [0.55, 0.55, 0.05, 0.85, 0.40], "obb_xy")
        nets["obb_bird"] = g.model("obb_bird", [_f("bird", ["B", c, bs, bs])], [_f("obb_xy", ["B", 5])])
        g = _Graph(rng)
        pooled = g.op("ReduceMean", ["front"], axes=[2, 3], keepdims=0)
        g.affine_sigmoid(pooled, c, [0.45, 0.75], [0.55, 0.85], "obb_z")
        nets["obb_front"] = g.model("obb_front", [_f("front", ["B", c, bs, bs])], [_f("obb_z", ["B", 2])])

    # encoder: per-point MLP + max-pool over points; mean over views and pixels; fusion
    g = _Graph(rng)
    h = g.op("Relu", [g.linear("points", 3, 16, 1.0, 0.1)])
    pp = g.op("ReduceMax", [h], axes=[1], keepdims=0)
    vv = g.op("ReduceMean", ["views"], axes=[3, 4], keepdims=0)  # [B, V, 2]
    vmax = g.op("ReduceMax", [vv], axes=[1], keepdims=0)  # view max-pool: [B, 2]
    cat = g.op("Concat", [pp, vmax], axis=1)
    g.op("Tanh", [g.linear(cat, 18, d, 2.0, 0.0)], "code")
    nets["encoder"] = g.model(
        "encoder",
        [_f("views", ["B", "V", 2, s, s]), _f("points", ["B", "P", 3])],
        [_f("code", ["B", d])],
    )

    nets["node_cls"] = _head(rng, d, "node_cls", lambda g: (
        g.linear("code", d, 3, 2.0, [0.0, -0.5, 0.6], "logits"),
        [_f("logits", ["N", 3])])[1])

    def split(g):
        g.op("Tanh", [g.linear("code", d, d, 2.5, 0.0)], "left")
        g.op("Tanh", [g.linear("code", d, d, 2.5, 0.0)], "right")
        return [_f("left", ["N", d]), _f("right", ["N", d])]

    nets["split"] = _head(rng, d, "split", split)

    def similar(g):
        g.op("Tanh", [g.linear("code", d, d, 2.5, 0.0)], "child")
        bias = np.zeros(16, dtype=np.float32)
        bias[:3] = [1.0, 0.0, 0.3]
        bias[3:12] = [3.0, 0.15, 0.1, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0]
        g.linear("code", d, 16, 0.2, bias, "params")
        return [_f("child", ["N", d]), _f("params", ["N", 16])]

    nets["similar"] = _head(rng, d, "similar", similar)
    nets["shape_cls"] = _head(rng, d, "shape_cls", lambda g: (
        g.linear("code", d, 3, 1.5, [0.5, 0.2, -0.5], "logits"), [_f("logits", ["N", 3])])[1])
    nets["cuboid"] = _head(rng, d, "cuboid", lambda g: (
        g.affine_sigmoid("code", d, [-1.5, -0.4, -0.4, 0.2, -0.4, -0.4, 0.02, 0.02],
                         [-0.2, 0.4, 0.4, 1.5, 0.4, 0.4, 0.15, 0.15], "params"),
        [_f("params", ["N", 8])])[1])
    nets["cylinder"] = _head(rng, d, "cylinder", lambda g: (
        g.affine_sigmoid("code", d, [-1.5, -0.4, -0.4, 0.2, -0.4, 0.1, 0.005],
                         [-0.2, 0.4, 0.0, 1.5, 0.4, 0.5, 0.05], "params"),
        [_f("params", ["N", 7])])[1])

    def irregular(g):
        g.affine_sigmoid("code", d, [-0.5, -0.3, -0.5, 0.1, 0.1, 0.1], [-0.1, -0.1, -0.1, 0.5, 0.3, 0.5], "box")
        flat = g.op("Sigmoid", [g.linear("code", d, r * r * r, 3.0, 0.0)])
        g.op("Reshape", [flat, g.const_i64([-1, r, r, r])], "occupancy")
        return [_f("box", ["N", 6]), _f("occupancy", ["N", r, r, r])]

    nets["irregular"] = _head(rng, d, "irregular", irregular)
    return nets


def make_bundle(out, seed: int = 0, view_size: int = 32, num_views: int = 4, num_points: int = 256,
                bird_size: int = 32, bird_channels: int = 2, code_dim: int = 128,
                occupancy_resolution: int = 8, box: bool = True) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    inputs = {
        "view_size": view_size,
        "num_views": num_views,
        "num_points": num_points,
        "bird_size": bird_size,
        "bird_channels": bird_channels,
        "code_dim": code_dim,
        "occupancy_resolution": occupancy_resolution,
    }
    networks = {}
    for name, model in build_networks(inputs, seed, box).items():
        path = out / f"{name}.onnx"
        path.write_bytes(model.SerializeToString())
        networks[name] = {"file": path.name, "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}
    manifest = {
        "format": "bridgerecon-model",
        "version": 1,
        "name": f"random-{seed}",
        "config": {"kind": "random test bundle (tests/make_bundle.py)", "seed": seed},
        "inputs": inputs,
        "normalisation": {"points": "bridge-local normalised frame (DESIGN.md)",
                          "views": "grey/255 and mask in (0,1)"},
        "networks": networks,
        "training_data": None,
        "metrics": {},
    }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--view-size", type=int, default=32)
    ap.add_argument("--num-views", type=int, default=4)
    ap.add_argument("--num-points", type=int, default=256)
    ap.add_argument("--bird-size", type=int, default=32)
    ap.add_argument("--code-dim", type=int, default=128)
    ap.add_argument("--occupancy-resolution", type=int, default=8)
    ap.add_argument("--no-box", action="store_true", help="leave out obb_bird / obb_front")
    a = ap.parse_args()
    m = make_bundle(a.out, a.seed, a.view_size, a.num_views, a.num_points, a.bird_size, 2,
                    a.code_dim, a.occupancy_resolution, not a.no_box)
    print(f"wrote {a.out} ({len(m['networks'])} networks)")


if __name__ == "__main__":
    main()
