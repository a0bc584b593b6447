"""Teacher-forced training of the encoder and tree heads on synthetic bridges.

``train(cfg, out)`` writes into ``out``: ``data/{train,val}.pt`` (sample cache),
``last.pt`` / ``best.pt`` (checkpoints: model, optimiser, scheduler, epoch, history),
``metrics.json`` (one record per epoch) and ``curve.png``. Running it again on the same
folder resumes from ``last.pt``.
"""

from __future__ import annotations

import json
import math
import random
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from . import data
from .config import Config, config_from_dict
from .losses import attribute_loss, tree_loss
from .models import NETWORK_NAMES, BridgeNet


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)


def lr_gamma(cfg: Config) -> float:
    """Per-epoch factor of the exponential decay from ``lr`` to ``lr_final``."""
    t = cfg.train
    return (t.lr_final / t.lr) ** (1.0 / max(t.epochs - 1, 1))


#: The encoder's attribute path: the attribute head and the close-ups' networks, which
#: only the attribute loss trains (models.Encoder.encode).
ATTRIBUTE_PATH = ("attributes", "probes", "profile", "strip")


def param_groups(model: BridgeNet, cfg: Config) -> list[dict[str, Any]]:
    """Adam's parameter groups: the tree networks at ``train.lr``, and with
    ``train.attribute_lr`` > 0 the attribute path (:data:`ATTRIBUTE_PATH`) of a model
    with the attribute head at that rate."""
    params = list(model.tree_parameters())
    if cfg.train.only:
        unknown = sorted(set(cfg.train.only) - set(NETWORK_NAMES[2:]))
        if unknown:
            raise ValueError(
                f"train.only: {unknown} are not tree networks ({', '.join(NETWORK_NAMES[2:])})"
            )
        keep = {id(p) for n in cfg.train.only for p in getattr(model, n).parameters()}
        params = [p for p in params if id(p) in keep]
    if not (cfg.train.attribute_lr > 0 and model.encoder.attributes is not None):
        return [{"params": params}]
    path = {
        id(p)
        for n in ATTRIBUTE_PATH
        if getattr(model.encoder, n) is not None
        for p in getattr(model.encoder, n).parameters()
    }
    return [
        {"params": [p for p in params if id(p) not in path]},
        {"params": [p for p in params if id(p) in path], "lr": cfg.train.attribute_lr},
    ]


@torch.no_grad()
def standardise_node_inputs(
    model: BridgeNet, samples: list[dict[str, Any]], cfg: Config, count: int = 256
) -> int:
    """Sets the node classifier's input standardisation (``model.node_cls_norm``: its
    batch norm's running mean and variance) to the mean and variance of its inputs on
    the true trees of the first ``count`` samples (teacher forcing, eval mode). Returns
    the number of node inputs read."""
    norm = model.node_cls.norm
    seen: list[torch.Tensor] = []
    hook = model.node_cls.register_forward_pre_hook(
        lambda _m, args: seen.append(
            torch.cat([args[0], args[1]], 1) if model.node_cls.root else args[0]
        )
    )
    try:
        run_epoch(model, samples[:count], cfg, None, list(range(min(count, len(samples)))))
    finally:
        hook.remove()
    x = torch.cat(seen)
    norm.running_mean.copy_(x.mean(0))
    norm.running_var.copy_(x.var(0))
    return len(x)


def run_epoch(
    model: BridgeNet,
    samples: list[dict[str, Any]],
    cfg: Config,
    opt: torch.optim.Optimizer | None,
    order: list[int],
    desc: str = "",
    progress: bool = False,
) -> dict[str, float]:
    """One pass (training when ``opt`` is given, else evaluation without gradients);
    returns sample-weighted means of the loss terms and teacher-forced accuracies."""
    train = opt is not None
    model.train(train)
    if train and cfg.train.only:  # the networks kept as they are run as at inference
        for n in NETWORK_NAMES[2:]:
            if n not in cfg.train.only:
                getattr(model, n).eval()
    bs = cfg.train.batch_size
    batches = [order[i : i + bs] for i in range(0, len(order), bs)]
    it = batches
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(batches, desc=desc, leave=False, mininterval=2.0)
        it = bar
    tot: dict[str, float] = {}
    n = 0
    for idx in it:
        b = data.collate([samples[i] for i in idx])
        with torch.set_grad_enabled(train):
            codes, logits = model.encoder.encode(
                b["views"], b["points"], b.get("probes"), b.get("profile"), b.get("strip")
            )
            loss, st = tree_loss(model, codes, b["trees"], cfg.loss)
            if logits is not None and "attributes" in b:
                la, ok, lab = attribute_loss(
                    logits, b["attributes"], b.get("counts"), cfg.loss.attribute_counts
                )
                loss = loss + cfg.loss.attributes * la
                st["l_attr"] = float(la.detach())
                st["attr_correct"], st["attr_labelled"] = ok, lab
            if train:
                opt.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
                opt.step()
        for k, v in st.items():
            w = len(idx) if k.startswith("l") else 1
            tot[k] = tot.get(k, 0.0) + v * w
        n += len(idx)
        if bar is not None:
            bar.set_postfix(loss=f"{st['loss']:.4f}")
    out = {k: tot[k] / n for k in ("loss", "l_cls", "l_shape", "l_sim", "l_attr") if k in tot}
    if tot.get("attr_labelled"):
        out["attribute_acc"] = tot["attr_correct"] / tot["attr_labelled"]
    out["node_acc"] = tot["node_correct"] / max(tot["nodes"], 1)
    out["shape_kind_acc"] = tot["kind_correct"] / max(tot["shapes"], 1)
    out["similar_type_acc"] = tot["sim_type_correct"] / max(tot["similars"], 1)
    return out


def plot_curve(history: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ep = [h["epoch"] for h in history]
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].semilogy(ep, [h["train"]["loss"] for h in history], label="train")
    ax[0].semilogy(ep, [h["val"]["loss"] for h in history], label="val")
    ax[0].set_xlabel("epoch")
    ax[0].set_ylabel("loss L")
    ax[0].legend()
    ax[1].plot(ep, [h["val"]["node_acc"] for h in history], label="val node acc")
    ax[1].plot(ep, [h["val"]["shape_kind_acc"] for h in history], label="val shape-kind acc")
    ax[1].set_xlabel("epoch")
    ax[1].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def warm_start_tensors(
    own: dict[str, torch.Tensor], start: dict[str, torch.Tensor]
) -> tuple[dict[str, torch.Tensor], list[str]]:
    """The tensors of ``start`` (a checkpoint's state dict) a model of state ``own``
    takes across a model change (e.g. probes or the deck strip added): each of the
    same name and shape, and each 2-D weight or bias that only grew (a layer
    whose input got a new feature block appended — the encoder's attribute head with
    the deck strip, the fusion with the count features — or that got new outputs
    after its old ones — the head with the counts), the start's entries first and
    zeros for the new ones, so the old outputs are what they were and the new inputs
    unheard until training weighs them. Returns (the tensors, the names of the widened
    ones); the rest start fresh."""
    same: dict[str, torch.Tensor] = {}
    grown: list[str] = []
    for k, v in start.items():
        if k not in own:
            continue
        o = own[k]
        if o.shape == v.shape:
            same[k] = v
        elif o.dim() == v.dim() and (o.dim() == 2 or k.endswith(".bias")) and all(
            a >= b for a, b in zip(o.shape, v.shape, strict=True)
        ):
            w = torch.zeros_like(o)
            w[tuple(slice(0, n) for n in v.shape)] = v
            same[k] = w
            grown.append(k)
    return same, grown


def train(
    cfg: Config,
    out: str | Path,
    *,
    max_minutes: float | None = None,
    progress: bool = True,
    init: str | Path | None = None,
    log=print,
) -> dict[str, Any]:
    """Trains (or resumes) into ``out``; returns {"model", "history", "best_epoch"}.
    ``init`` (a ``best.pt``/``last.pt``, or a bundle folder: ``onnx_export.load_bundle``)
    starts a fresh run from those weights
    (fine-tuning); when its model config differs, the tensors of the same name and
    shape are taken and the rest start fresh (a warm start); a run that resumes from
    ``out/last.pt`` ignores it."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(cfg.train.threads)
    seed_everything(cfg.train.seed)
    t0 = time.time()
    tr = data.make_split(cfg, "train", out / "data", progress=progress)
    va = data.make_split(cfg, "val", out / "data", progress=progress)
    log(f"data: {len(tr)} train, {len(va)} val samples ({time.time() - t0:.1f} s)")
    model = BridgeNet(cfg.model)
    if cfg.train.only:  # the rest need no gradients (nor their backward pass)
        for n in NETWORK_NAMES:
            if n not in cfg.train.only:
                getattr(model, n).requires_grad_(False)
    opt = torch.optim.Adam(param_groups(model, cfg), lr=cfg.train.lr, betas=(0.9, 0.999))
    sched = torch.optim.lr_scheduler.ExponentialLR(opt, gamma=lr_gamma(cfg))
    history: list[dict[str, Any]] = []
    start, best = 0, math.inf
    best_epoch = -1
    last = out / "last.pt"
    norm_given = False  # the node classifier's input standardisation came from --init
    if last.exists():
        ck = torch.load(last, weights_only=False)
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["opt"])
        sched.load_state_dict(ck["sched"])
        history, start = ck["history"], ck["epoch"] + 1
        best, best_epoch = ck["best"], ck["best_epoch"]
        torch.set_rng_state(ck["rng"])
        log(f"resumed from {last} at epoch {start}")
        saved = config_from_dict(ck.get("config", {}), str(last)).to_dict()["loss"]
        if saved != cfg.to_dict()["loss"]:
            # validation losses under other weights are not comparable: best.pt is
            # chosen again from the epochs run with the current loss
            best, best_epoch = math.inf, -1
            log("the loss weights differ from the checkpoint's: best.pt is chosen afresh")
    elif init is not None:
        if Path(init).is_dir():  # a bundle: its tree networks read back from ONNX
            from .onnx_export import bundle_checkpoint

            ik = bundle_checkpoint(init)[0]
        else:
            ik = torch.load(init, weights_only=False)
        unknown = sorted(set(cfg.train.fresh) - set(NETWORK_NAMES))
        if unknown:
            raise ValueError(f"train.fresh: {unknown} are not networks ({', '.join(NETWORK_NAMES)})")
        fresh = tuple(f"{n}." for n in cfg.train.fresh)
        if fresh:
            ik = {**ik, "model": {k: v for k, v in ik["model"].items() if not k.startswith(fresh)}}
        if ik.get("config", {}).get("model") == cfg.to_dict()["model"] and not fresh:
            model.load_state_dict(ik["model"])
            log(f"initialised from {init} (epoch {ik.get('epoch')})")
        else:
            same, grown = warm_start_tensors(model.state_dict(), ik["model"])
            if not same:
                raise ValueError(
                    f"{init}: no tensor of its model has the name and shape of one of "
                    f"{cfg.name!r}'s; nothing to start from"
                )
            own = model.state_dict()
            model.load_state_dict(same, strict=False)
            fresh = sorted(k for k in own if k not in same)
            log(
                f"warm start from {init} (epoch {ik.get('epoch')}): {len(same)} of "
                f"{len(own)} tensors taken"
                + (f" ({', '.join(grown)} widened, new inputs at 0)" if grown else "")
                + f"; fresh: {', '.join(fresh)}"
            )
        norm_given = "node_cls.norm.running_mean" in ik["model"]
    if start == 0 and model.node_cls.norm is not None and not norm_given:
        n = standardise_node_inputs(model, tr, cfg)
        log(f"node classifier inputs standardised on {n} node codes of the first training bridges")
    for epoch in range(start, cfg.train.epochs):
        last_s = history[-1]["seconds"] if history else 0.0
        if max_minutes is not None and (time.time() - t0 + last_s) / 60 > max_minutes:
            log(
                f"time limit of {max_minutes} min: no time for epoch {epoch} "
                f"(the last one took {last_s:.0f} s)"
            )
            break
        te = time.time()
        g = random.Random(cfg.train.seed * 100003 + epoch)
        order = list(range(len(tr)))
        g.shuffle(order)
        lr = opt.param_groups[0]["lr"]
        trm = run_epoch(model, tr, cfg, opt, order, f"epoch {epoch}", progress)
        vam = run_epoch(model, va, cfg, None, list(range(len(va))))
        sched.step()
        rec = {"epoch": epoch, "lr": lr, "seconds": time.time() - te, "train": trm, "val": vam}
        history.append(rec)
        log(
            f"epoch {epoch}: train {trm['loss']:.4f} val {vam['loss']:.4f} node acc "
            f"{vam['node_acc']:.4f} kind acc {vam['shape_kind_acc']:.4f}"
            + (f" attr acc {vam['attribute_acc']:.4f}" if "attribute_acc" in vam else "")
            + f" ({rec['seconds']:.0f} s)"
        )
        if vam["loss"] < best:
            best, best_epoch = vam["loss"], epoch
            torch.save(
                {"model": model.state_dict(), "config": cfg.to_dict(), "epoch": epoch},
                out / "best.pt",
            )
        if (epoch + 1) % cfg.train.checkpoint_every == 0 or epoch + 1 == cfg.train.epochs:
            ck = {
                "model": model.state_dict(),
                "opt": opt.state_dict(),
                "sched": sched.state_dict(),
                "epoch": epoch,
                "history": history,
                "best": best,
                "best_epoch": best_epoch,
                "rng": torch.get_rng_state(),
                "config": cfg.to_dict(),
            }
            torch.save(ck, out / "last.tmp")
            (out / "last.tmp").replace(last)
        (out / "metrics.json").write_text(json.dumps(history, indent=1))
        plot_curve(history, out / "curve.png")
    if (out / "best.pt").exists():
        model.load_state_dict(torch.load(out / "best.pt", weights_only=False)["model"])
    return {"model": model, "history": history, "best_epoch": best_epoch}
