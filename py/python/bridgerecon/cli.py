"""``bridgerecon`` command line: ``train``, ``evaluate``, ``export``, ``checkpoint``.

    python -m bridgerecon.cli train --config py/configs/cpu.toml --out runs/cpu \
        [--max-minutes 35] [--bundle models/default]
    python -m bridgerecon.cli evaluate --model models/default [--data py/configs/cpu.toml]
        [--count 100] [--json out.json]
    python -m bridgerecon.cli export --checkpoint runs/cpu/best.pt --out models/x
    python -m bridgerecon.cli checkpoint --bundle models/default --out runs/default.pt
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def _train(a: argparse.Namespace) -> int:
    from .config import load_config
    from .train import train

    cfg = load_config(a.config)
    t0 = time.time()
    res = train(
        cfg, a.out, max_minutes=a.max_minutes, progress=not a.no_progress, init=a.init
    )
    print(
        f"trained {len(res['history'])} epochs in total; best epoch {res['best_epoch']} "
        f"({(time.time() - t0) / 60:.1f} min this run)",
        flush=True,
    )
    if a.bundle:
        from .evaluate import evaluate_torch
        from .onnx_export import check_parity, export_bundle

        model = res["model"].eval()
        metrics = evaluate_torch(model, cfg, count=a.test_count, cache_dir=Path(a.out) / "data")
        (Path(a.out) / "test_metrics.json").write_text(json.dumps(metrics, indent=1))
        hist = res["history"]
        td = {
            "generator": "bridgerecon-synth",
            "preset": cfg.data.preset,
            "seed": cfg.data.seed,
            "count": cfg.data.train_count,
            "val_count": cfg.data.val_count,
            "test_count": metrics["bridges"],
            "epochs": len(hist),
            "best_epoch": res["best_epoch"],
            "train_seconds": sum(h["seconds"] for h in hist),
        }
        export_bundle(model, cfg, a.bundle, training_data=td, metrics=metrics)
        print(json.dumps(metrics, indent=1))
        diffs = check_parity(model, cfg, a.bundle)
        print(f"onnx parity: max |ort - torch| = {max(diffs.values()):.2e}")
    return 0


def _train_box(a: argparse.Namespace) -> int:
    import torch

    from .boxes import evaluate_boxes, train_boxes
    from .config import load_config

    cfg = load_config(a.config)
    torch.set_num_threads(cfg.train.threads)
    ck = Path(a.out) / "box.pt"
    if ck.exists():  # trained already: evaluate only
        from .models import BridgeNet

        bk = torch.load(ck, weights_only=False)
        model = BridgeNet(cfg.model)
        model.obb_bird.load_state_dict(bk["obb_bird"])
        model.obb_front.load_state_dict(bk["obb_front"])
        print(f"loaded {ck}; evaluating")
    else:
        model = train_boxes(cfg, a.out)
    m = evaluate_boxes(model, cfg)
    (Path(a.out) / "box_test_metrics.json").write_text(json.dumps(m, indent=1))
    print(json.dumps(m, indent=1))
    return 0


def _bundle(a: argparse.Namespace) -> int:
    """Tree checkpoint (+ box checkpoint) + their test metrics -> one bundle."""
    import torch

    from .config import config_from_dict
    from .models import NETWORK_NAMES, BridgeNet
    from .onnx_export import check_parity, export_bundle

    ck = torch.load(a.checkpoint, weights_only=False)
    cfg = config_from_dict(ck["config"], a.checkpoint)
    model = BridgeNet(cfg.model)
    state = ck["model"]
    if a.box_checkpoint:  # the box networks come from there (possibly a newer design)
        state = {k: v for k, v in state.items() if not k.startswith(("obb_bird.", "obb_front."))}
        missing, unexpected = model.load_state_dict(state, strict=False)
        if unexpected or any(not k.startswith(("obb_bird.", "obb_front.")) for k in missing):
            raise SystemExit(f"{a.checkpoint}: does not fit the model config: {missing} {unexpected}")
    else:
        model.load_state_dict(state)
    nets = NETWORK_NAMES[2:]
    metrics = json.loads(Path(a.metrics).read_text()) if a.metrics else {}
    metrics.pop("per_bridge", None)
    td = json.loads(Path(a.training_data).read_text()) if a.training_data else None
    old = Path(a.out) / "manifest.json"
    if td is None and old.exists():  # keep what the training run recorded
        td = json.loads(old.read_text()).get("training_data")
    if a.box_checkpoint:
        bk = torch.load(a.box_checkpoint, weights_only=False)
        if "box" in bk.get("config", {}):  # the box run's own settings
            cfg.box = config_from_dict({"box": bk["config"]["box"]}, a.box_checkpoint).box
        model.obb_bird.load_state_dict(bk["obb_bird"])
        model.obb_front.load_state_dict(bk["obb_front"])
        nets = NETWORK_NAMES
        if a.box_metrics:
            metrics["box"] = json.loads(Path(a.box_metrics).read_text())
        td = dict(td or {})
        td["box"] = {
            "generator": "bridgerecon-synth written workspaces (dense cloud)",
            "preset": cfg.data.preset,
            "seed": cfg.data.seed,
            "count": cfg.box.train_count,
            "val_count": cfg.box.val_count,
            "test_count": cfg.box.test_count,
            "epochs": cfg.box.epochs,
        }
    if a.box_from and a.box_checkpoint:
        raise SystemExit("--box-from and --box-checkpoint both give the box networks: pick one")
    src = _box_networks_of(Path(a.box_from)) if a.box_from else None
    if src is not None:
        td = dict(td or {})
        if src["training_data"] is not None:
            td["box"] = src["training_data"]
        if src["metrics"] is not None:
            metrics["box"] = src["metrics"]
    man = export_bundle(model.eval(), cfg, a.out, networks=nets, metrics=metrics, training_data=td)
    diffs = check_parity(model, cfg, a.out)
    print(f"onnx parity: max |ort - torch| = {max(diffs.values()):.2e}")
    if src is not None:
        _add_box_networks(Path(a.out), man, src)
        print(f"box networks (obb_bird, obb_front) copied from {a.box_from}")
    return 0


def _box_networks_of(bundle: Path) -> dict:
    """The box networks of an existing bundle: their files (sha256 checked against its
    manifest), the view normalisation, the box config, training data and metrics."""
    import hashlib

    mpath = bundle / "manifest.json"
    if not mpath.exists():
        raise SystemExit(f"{mpath}: no such file (--box-from wants a model bundle folder)")
    man = json.loads(mpath.read_text())
    files = {}
    for n in ("obb_bird", "obb_front"):
        e = man.get("networks", {}).get(n)
        if e is None:
            raise SystemExit(f"{mpath}: has no {n} network; --box-from needs both box networks")
        blob = (bundle / e["file"]).read_bytes()
        if hashlib.sha256(blob).hexdigest() != e["sha256"]:
            raise SystemExit(f"{bundle / e['file']}: sha256 differs from {mpath}'s; not copied")
        files[n] = (e, blob)
    return {
        "files": files,
        "box_views": man.get("normalisation", {}).get("box_views"),
        "box_config": man.get("config", {}).get("box"),
        "box_inputs": {k: man.get("inputs", {}).get(k) for k in ("bird_size", "bird_channels")},
        "training_data": man.get("training_data", {}).get("box"),
        "metrics": man.get("metrics", {}).get("test", {}).get("box"),
    }


def _add_box_networks(out: Path, man: dict, src: dict) -> None:
    """Writes the box networks of :func:`_box_networks_of` into the bundle ``out`` whose
    manifest is ``man`` (the files first, the manifest last, through a temporary file)."""
    for k, v in src["box_inputs"].items():
        if v is not None and man["inputs"].get(k) != v:
            raise SystemExit(
                f"--box-from: its box networks take {k} = {v}, this config {man['inputs'].get(k)}"
            )
    for n, (e, blob) in src["files"].items():
        (out / e["file"]).write_bytes(blob)
        man["networks"][n] = dict(e)
    if src["box_views"] is not None:
        man["normalisation"]["box_views"] = src["box_views"]
    if src["box_config"] is not None:
        man["config"]["box"] = src["box_config"]
    tmp = out / "manifest.json.tmp"
    tmp.write_text(json.dumps(man, indent=2) + "\n")
    tmp.replace(out / "manifest.json")


def _evaluate(a: argparse.Namespace) -> int:
    from .config import config_from_dict, load_config
    from .evaluate import evaluate_bundle

    man = json.loads((Path(a.model) / "manifest.json").read_text())
    cfg = load_config(a.data) if a.data else config_from_dict(man["config"], "manifest")
    metrics = evaluate_bundle(
        a.model,
        cfg,
        count=a.count,
        deck_panels=not a.no_deck_panels,
        cable_fans=not a.no_cable_fans,
        pier_rows=not a.no_pier_rows,
        box_girder=not a.no_box_girder,
        fit_points=a.fit_points,
        fit_evaluations=a.fit_evaluations,
        **({"surface_points": a.surface_points} if a.surface_points else {}),
    )
    text = json.dumps(metrics, indent=1)
    print(text)
    if a.json:
        Path(a.json).write_text(text)
    return 0


def _checkpoint(a: argparse.Namespace) -> int:
    """A bundle's tree networks read back from ONNX into a torch checkpoint."""
    import torch

    from .onnx_export import bundle_checkpoint

    try:
        ck, diffs = bundle_checkpoint(a.bundle)
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    torch.save(ck, tmp)
    tmp.replace(out)
    print(
        f"{out}: the tree networks of {a.bundle} (onnx parity "
        f"max |ort - torch| = {max(diffs.values()):.2e})"
    )
    return 0


def _export(a: argparse.Namespace) -> int:
    import torch

    from .config import config_from_dict
    from .models import BridgeNet
    from .onnx_export import check_parity, export_bundle

    ck = torch.load(a.checkpoint, weights_only=False)
    cfg = config_from_dict(ck["config"], a.checkpoint)
    model = BridgeNet(cfg.model)
    model.load_state_dict(ck["model"])
    export_bundle(model.eval(), cfg, a.out)
    diffs = check_parity(model, cfg, a.out)
    print(f"onnx parity: max |ort - torch| = {max(diffs.values()):.2e}")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="bridgerecon",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train", help="train on synthetic bridges (resumes from OUT/last.pt)")
    t.add_argument("--config", required=True)
    t.add_argument("--out", required=True)
    t.add_argument(
        "--max-minutes",
        type=float,
        default=None,
        help="stop before an epoch once this much time has passed",
    )
    t.add_argument(
        "--bundle",
        default=None,
        help="after training: evaluate on the test split and export a bundle here",
    )
    t.add_argument("--test-count", type=int, default=None)
    t.add_argument(
        "--init",
        default=None,
        help="start a new run from these weights (a best.pt / last.pt, or a bundle folder "
        "such as models/default, read back from its ONNX files); of another model config, "
        "the tensors of the same name and shape (a warm start)",
    )
    t.add_argument("--no-progress", action="store_true")
    t.set_defaults(fn=_train)
    e = sub.add_parser("evaluate", help="evaluate a model bundle on a config's test split")
    e.add_argument("--model", required=True, help="bundle folder (models/<name>)")
    e.add_argument(
        "--data",
        default=None,
        help="config TOML whose test split to use (default: the bundle's training config)",
    )
    e.add_argument("--count", type=int, default=None)
    e.add_argument("--json", default=None)
    e.add_argument(
        "--no-deck-panels",
        action="store_true",
        help="keep the decoded panel row (recon's --no-deck-panels): no panel count and "
        "length from the deck strip",
    )
    e.add_argument(
        "--no-cable-fans",
        action="store_true",
        help="keep the decoded cable fans (recon's --no-cable-fans): no anchors from the "
        "points above the deck",
    )
    e.add_argument(
        "--no-pier-rows",
        action="store_true",
        help="keep the decoded row of piers and abutment (recon's --no-pier-rows): no "
        "piers or abutment from the points under the deck",
    )
    e.add_argument(
        "--no-box-girder",
        action="store_true",
        help="leave a box girder's segment to the fit (recon's --no-box-girder): no "
        "section from the deck's band and strip",
    )
    e.add_argument(
        "--fit-points",
        type=int,
        default=0,
        help="also fit each decoded tree to this many points of its sample's cloud as "
        "reconstruct does (its 24000; 0: no fit) and report the fitted trees' figures "
        "('fitted')",
    )
    e.add_argument(
        "--fit-evaluations", type=int, default=10000, help="the fit's cost evaluations at most"
    )
    e.add_argument(
        "--surface-points",
        type=int,
        default=None,
        help="surface samples per model for the Chamfer (default: evaluate.SURFACE_POINTS, "
        "1000000, as the CLI's eval; 'chamfer_floor_mean' is the same metric between two "
        "samplings of the truth)",
    )
    e.set_defaults(fn=_evaluate)
    tb = sub.add_parser("train-box", help="train the box networks (obb_bird, obb_front)")
    tb.add_argument("--config", required=True)
    tb.add_argument("--out", required=True)
    tb.set_defaults(fn=_train_box)
    bu = sub.add_parser("bundle", help="tree (+ box) checkpoints and metrics -> a bundle")
    bu.add_argument("--checkpoint", required=True, help="tree training best.pt")
    bu.add_argument("--box-checkpoint", default=None, help="train-box's box.pt")
    bu.add_argument("--metrics", default=None, help="test_metrics.json of the tree model")
    bu.add_argument("--box-metrics", default=None, help="box_test_metrics.json")
    bu.add_argument(
        "--box-from",
        default=None,
        help="copy the box networks (and their metrics) from this bundle instead "
        "(retrained tree networks beside the box networks already shipped)",
    )
    bu.add_argument("--training-data", default=None, help="JSON for manifest training_data")
    bu.add_argument("--out", required=True)
    bu.set_defaults(fn=_bundle)
    c = sub.add_parser(
        "checkpoint",
        help="read a bundle's tree networks back from ONNX into a torch checkpoint "
        "(to fine-tune or evaluate a shipped model: train --init, eval_checkpoint)",
    )
    c.add_argument("--bundle", required=True, help="bundle folder (models/<name>)")
    c.add_argument("--out", required=True, help="checkpoint file to write (e.g. runs/x/model.pt)")
    c.set_defaults(fn=_checkpoint)
    x = sub.add_parser("export", help="export a checkpoint to a bundle")
    x.add_argument("--checkpoint", required=True)
    x.add_argument("--out", required=True)
    x.set_defaults(fn=_export)
    a = p.parse_args(argv)
    return int(a.fn(a))


if __name__ == "__main__":
    sys.exit(main())
