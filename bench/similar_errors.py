"""Teacher-forced errors of the similar head's parameters on the test split.

    .venv/bin/python bench/similar_errors.py runs/cpu6/last.pt --cache runs/cpu6/data \
        [--count 100] [--json out.json]

Along each test tree's true structure (teacher forcing, as training scores it), every
similar node's predicted 16-vector against the truth, by type: the type accuracy, each
body entry's mean and median absolute error, the copy counts' exact rate and median
relative error (rounded as the decoder rounds them), and the angle between the
predicted and true translate-1D direction / reflection normal. What the loss weights
of ``[loss]`` (count, count_relative, reflect, direction) are tuned against.
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py" / "python"))

from bridgerecon import data
from bridgerecon.config import config_from_dict
from bridgerecon.losses import tree_loss
from bridgerecon.models import BridgeNet

ENTRIES = {
    0: ["count", "distance", "dir_x", "dir_y", "dir_z"],
    1: [
        "count",
        "d1",
        "d2",
        "dir1_x",
        "dir1_y",
        "dir1_z",
        "dir2_x",
        "dir2_y",
        "dir2_z",
        "sag_0",
        "sag_1",
    ],
    2: ["offset", "normal_x", "normal_y", "normal_z"],
}
TYPES = {0: "translate1d", 1: "translate2d", 2: "reflect"}


def similar_pairs(model, cfg, samples, batch=8):
    """{type: [(true 16-vector, predicted 16-vector)]} along the true trees (the
    training loss's own teacher-forced walk)."""
    rows = {0: [], 1: [], 2: []}
    with torch.no_grad():
        for s0 in range(0, len(samples), batch):
            b = data.collate(samples[s0 : s0 + batch])
            codes, _ = model.encoder.encode(
                b["views"], b["points"], b.get("probes"), b.get("profile"), b.get("strip")
            )
            sink = []
            tree_loss(model, codes, b["trees"], cfg.loss, similar_sink=sink)
            for gt, pred in sink:
                for g, p in zip(gt.double().numpy(), pred.double().numpy()):
                    rows[int(g[:3].argmax())].append((g, p))
    return rows


def _angle(pred, true):
    d = pred / np.maximum(np.linalg.norm(pred, axis=1, keepdims=True), 1e-12)
    return np.arccos(np.clip(np.abs((d * true).sum(1)), 0.0, 1.0))


def summarise(rows):
    out = {}
    for t, rs_ in rows.items():
        if not rs_:
            continue
        gt = np.stack([r[0] for r in rs_])
        pr = np.stack([r[1] for r in rs_])
        rec = {
            "nodes": len(rs_),
            "type_accuracy": float(np.mean(pr[:, :3].argmax(1) == t)),
        }
        for e, name in enumerate(ENTRIES[t]):
            err = np.abs(pr[:, 3 + e] - gt[:, 3 + e])
            rec[name] = {"mae": float(err.mean()), "median": float(np.median(err))}
        if t <= 1:
            n = np.maximum(np.round(pr[:, 3]), 1.0)
            rec["count_exact_rate"] = float(np.mean(n == gt[:, 3]))
            rec["count_rel_error_median"] = float(
                np.median(np.abs(n - gt[:, 3]) / gt[:, 3])
            )
            # the copies' extent, (count - 1) · step (what the cloud shows even where the
            # copies cannot be counted), against the truth's: median relative error
            steps = {0: {"distance": 4}, 1: {"d1": 4, "d2": 5}}[t]
            for name, k in steps.items():
                true = (gt[:, 3] - 1) * np.abs(gt[:, k])
                pred = (n - 1) * np.abs(pr[:, k])
                ok = true > 1e-9
                rel = np.abs(pred[ok] - true[ok]) / true[ok]
                rec[f"extent_{name}_rel_error_median"] = (
                    float(np.median(rel)) if ok.any() else None
                )
        if t == 0:
            ang = _angle(pr[:, 5:8], gt[:, 5:8])
            rec["dir_angle_median"], rec["dir_angle_p90"] = (
                float(np.median(ang)),
                float(np.quantile(ang, 0.9)),
            )
        if t == 2:
            ang = _angle(pr[:, 4:7], gt[:, 4:7])
            rec["normal_angle_median"] = float(np.median(ang))
            rec["normal_angle_p90"] = float(np.quantile(ang, 0.9))
        out[TYPES[t]] = rec
    return out


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("checkpoint")
    ap.add_argument(
        "--cache", default=None, help="the run's data folder (test.pt cache)"
    )
    ap.add_argument(
        "--count", type=int, default=None, help="test bridges (default: the config's)"
    )
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    torch.set_num_threads(1)
    ck = torch.load(a.checkpoint, weights_only=False)
    cfg = config_from_dict(ck["config"], a.checkpoint)
    model = BridgeNet(cfg.model)
    model.load_state_dict(ck["model"])
    samples = data.make_split(cfg, "test", a.cache)[: a.count]
    s = summarise(similar_pairs(model.eval(), cfg, samples))
    s["checkpoint"], s["checkpoint_epoch"], s["bridges"] = (
        a.checkpoint,
        ck.get("epoch"),
        len(samples),
    )
    print(
        "| type | nodes | type acc | count exact | count rel err (median) | angle median / p90 |"
    )
    print("|---|---:|---:|---:|---:|---:|")
    for t in TYPES.values():
        r = s.get(t)
        if r is None:
            continue
        ang = r.get("dir_angle_median", r.get("normal_angle_median"))
        p90 = r.get("dir_angle_p90", r.get("normal_angle_p90"))
        print(
            f"| {t} | {r['nodes']} | {r['type_accuracy']:.3f} | "
            + (
                f"{r['count_exact_rate']:.3f} | {r['count_rel_error_median']:.3f} | "
                if "count_exact_rate" in r
                else "– | – | "
            )
            + (f"{ang:.3f} / {p90:.3f} |" if ang is not None else "– |")
        )
    for t in ("translate1d", "translate2d"):
        ext = {k[7:-17]: v for k, v in s.get(t, {}).items() if k.startswith("extent_")}
        if ext:
            print(
                f"{t} extent (count - 1) · step, median relative error: "
                + ", ".join(f"{k} {v:.3f}" for k, v in ext.items() if v is not None)
            )
    if "reflect" in s:
        print(
            f"reflect offset mae {s['reflect']['offset']['mae']:.4f} (median {s['reflect']['offset']['median']:.4f})"
        )
    if "translate1d" in s:
        print(
            f"translate1d distance mae {s['translate1d']['distance']['mae']:.4f} (median {s['translate1d']['distance']['median']:.4f})"
        )
    if a.json:
        Path(a.json).write_text(json.dumps(s, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
