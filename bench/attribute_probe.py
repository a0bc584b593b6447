"""What the encoder's inputs tell of the generator's structural parameters.

    .venv/bin/python bench/attribute_probe.py runs/cpu7a/last.pt --cache runs/cpu6/data
    .venv/bin/python bench/attribute_probe.py runs/cpu7a/last.pt --cache runs/cpu6/data \
        --probes-only truss_type [--deck] [--epochs 8]
    .venv/bin/python bench/attribute_probe.py runs/cpu10/last.pt --cache runs/cpu10/data \
        --strip-only truss_type [--epochs 8]
    .venv/bin/python bench/attribute_probe.py runs/cpu10/last.pt --cache runs/cpu10/data \
        --strip-spectrum

The first form: the attribute head's accuracy per attribute (data.ATTRIBUTES) on the test
split, and the family's confusion; with the head's copy counts (model.attribute_counts),
their exact rate, share within 2 % and median relative error (data.COUNTS). The second: a point network trained on the probes alone
(the train split's cached probes, no views, points or profile) for one attribute, its
train and test accuracy per epoch: whether the probes carry that attribute at all;
``--strip-only`` the same with the deck strip (models.StripNet) alone;
``--strip-spectrum`` the panel count read off the strip by its strongest frequency.
``--deck`` recentres each slab's up coordinate on its median and stretches it ×8 (the
probes' up is over the whole box height, where a deck is ~0.07 thick). Seeded.
"""

import argparse
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py" / "python"))

from bridgerecon import data
from bridgerecon.config import config_from_dict
from bridgerecon.models import ATTRIBUTE_CLASSES, BridgeNet, ProbeNet, StripNet


def head_accuracy(model, samples):
    logits, targets, counts = [], [], []
    with torch.no_grad():
        for i in range(0, len(samples), 16):
            b = data.collate(samples[i : i + 16])
            _, lg = model.encoder.encode(
                b["views"], b["points"], b.get("probes"), b.get("profile"), b.get("strip")
            )
            logits.append(lg.numpy())
            targets.append(b["attributes"].numpy())
            counts.append(b["counts"].numpy())
    p, t = np.concatenate(logits), np.concatenate(targets)
    k = 0
    print("| attribute | labelled | accuracy | prior (largest class) |")
    print("|---|---:|---:|---:|")
    for a, (name, n) in enumerate(zip(data.ATTRIBUTES, ATTRIBUTE_CLASSES)):
        lg, y = p[:, k : k + n], t[:, a]
        k += n
        ok = y >= 0
        prior = np.bincount(y[ok], minlength=n).max() / max(ok.sum(), 1)
        print(
            f"| {name} | {ok.sum()} | {np.mean(lg[ok].argmax(1) == y[ok]):.3f} | {prior:.3f} |"
        )
    if p.shape[1] > k:  # the head's copy counts (model.attribute_counts)
        c = np.concatenate(counts)
        print("| count | labelled | exact (rounded) | within 2 % | median relative error |")
        print("|---|---:|---:|---:|---:|")
        for j, name in enumerate(data.COUNTS):
            ok = np.isfinite(c[:, j])
            pred, true = np.round(np.exp(p[ok, k + j])), np.round(np.exp(c[ok, j]))
            rel = np.abs(pred - true) / true
            print(
                f"| {name} | {ok.sum()} | {np.mean(pred == true):.3f} | "
                f"{np.mean(rel <= 0.02):.3f} | {np.median(rel):.3f} |"
            )
    fam = data.ATTRIBUTES["family"]
    conf = Counter(zip(t[:, 0].tolist(), p[:, :4].argmax(1).tolist()))
    print(
        "family confusion (true → predicted): "
        + ", ".join(
            f"{fam[a]} → {fam[b]}: {c}" for (a, b), c in sorted(conf.items()) if a != b
        )
    )


def probe_tensors(samples, attr, deck):
    xs, ys = [], []
    for s in samples:
        y = int(s["attributes"][attr])
        if y < 0:
            continue
        p = np.asarray(s["probes"], dtype=np.float32).copy()
        if deck:
            z = p[:, :, 2]
            p[:, :, 2] = np.clip(
                (z - np.median(z, axis=1, keepdims=True)) * 8.0, -3.0, 3.0
            )
        xs.append(p)
        ys.append(y)
    return torch.tensor(np.stack(xs)), torch.tensor(ys)


class ProbeClassifier(nn.Module):
    """The encoder's probe network (models.ProbeNet) and an FC head on its features."""

    def __init__(self, probes, classes, widths=(64, 128, 256)):
        super().__init__()
        self.probes = ProbeNet(list(widths), probes)
        self.head = nn.Sequential(
            nn.Linear(self.probes.out_dim, 128), nn.PReLU(), nn.Linear(128, classes)
        )

    def forward(self, x):
        return self.head(self.probes(x))


def strip_tensors(samples, attr):
    xs, ys = [], []
    for s in samples:
        y = int(s["attributes"][attr])
        if y >= 0:
            xs.append(np.asarray(s["strip"], dtype=np.float32))
            ys.append(y)
    return torch.tensor(np.stack(xs)), torch.tensor(ys)


class StripClassifier(nn.Module):
    """The encoder's deck-strip network (models.StripNet) and an FC head."""

    def __init__(self, classes):
        super().__init__()
        self.strip = StripNet()
        self.head = nn.Sequential(
            nn.Linear(self.strip.out_dim, 128), nn.PReLU(), nn.Linear(128, classes)
        )

    def forward(self, x):
        return self.head(self.strip(x))


def probes_only(cfg, cache, name, deck, epochs, seed, strip=False):
    attr = list(data.ATTRIBUTES).index(name)
    if strip:
        xtr, ytr = strip_tensors(data.make_split(cfg, "train", cache), attr)
        xte, yte = strip_tensors(data.make_split(cfg, "test", cache), attr)
    else:
        xtr, ytr = probe_tensors(data.make_split(cfg, "train", cache), attr, deck)
        xte, yte = probe_tensors(data.make_split(cfg, "test", cache), attr, deck)
    classes = len(data.ATTRIBUTES[name])
    prior = np.bincount(ytr.numpy(), minlength=classes).max() / len(ytr)
    print(
        f"{name}: {len(ytr)} train / {len(yte)} test labelled; train prior {prior:.3f}"
    )
    torch.manual_seed(seed)
    net = StripClassifier(classes) if strip else ProbeClassifier(xtr.shape[1], classes)
    opt = torch.optim.Adam(net.parameters(), 1e-3)
    t0 = time.time()
    for ep in range(epochs):
        net.train()
        perm = torch.randperm(len(xtr))
        for i in range(0, len(perm), 32):
            idx = perm[i : i + 32]
            loss = F.cross_entropy(net(xtr[idx]), ytr[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
        net.eval()
        with torch.no_grad():
            acc = (net(xte).argmax(1) == yte).float().mean().item()
            tacc = (net(xtr[:500]).argmax(1) == ytr[:500]).float().mean().item()
        print(
            f"epoch {ep}: test {acc:.3f} train {tacc:.3f} ({time.time() - t0:.0f} s)",
            flush=True,
        )


def strip_spectrum(samples):
    """The panel count read off the deck strip without learning: per plane (elevation,
    lower plan, upper plan), the column sums along the half length less their mean,
    the strongest frequency of their real FFT from 3 cycles up, as cycles per half
    length, against the tree's panels per half (data.COUNTS), by family."""
    fam = data.ATTRIBUTES["family"]
    rows: dict[tuple[int, int], list[tuple[float, float]]] = {}
    for s in samples:
        c = np.asarray(s["counts"], dtype=np.float64)
        if not np.isfinite(c[0]):
            continue
        true = float(np.round(np.exp(c[0])))
        st = np.asarray(s["strip"], dtype=np.float64).reshape(3, -1, s["strip"].shape[-1])
        for plane in range(3):
            col = st[plane].sum(0)
            sp = np.abs(np.fft.rfft(col - col.mean()))
            sp[:3] = 0.0
            rows.setdefault((int(s["attributes"][0]), plane), []).append(
                (float(np.argmax(sp)), true)
            )
    print("| family | plane | bridges | exact | within 2 % | median relative error |")
    print("|---|---|---:|---:|---:|---:|")
    for (f, plane), v in sorted(rows.items()):
        pred, true = np.array(v).T
        rel = np.abs(pred - true) / true
        name = ("elevation", "lower plan", "upper plan")[plane]
        print(
            f"| {fam[f] if f >= 0 else '?'} | {name} | {len(v)} | {np.mean(pred == true):.3f} | "
            f"{np.mean(rel <= 0.02):.3f} | {np.median(rel):.3f} |"
        )


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "checkpoint", help="a tree-training checkpoint (its config and data cache)"
    )
    ap.add_argument("--cache", default=None, help="the run's data folder")
    ap.add_argument("--probes-only", default=None, metavar="ATTRIBUTE")
    ap.add_argument("--strip-only", default=None, metavar="ATTRIBUTE")
    ap.add_argument(
        "--strip-spectrum",
        action="store_true",
        help="the panel count as the deck strip's strongest frequency, by family",
    )
    ap.add_argument("--deck", action="store_true")
    ap.add_argument("--epochs", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    torch.set_num_threads(1)
    ck = torch.load(a.checkpoint, weights_only=False)
    cfg = config_from_dict(ck["config"], a.checkpoint)
    if a.strip_spectrum:
        strip_spectrum(data.make_split(cfg, "test", a.cache))
        return 0
    if a.probes_only or a.strip_only:
        name = a.strip_only or a.probes_only
        probes_only(cfg, a.cache, name, a.deck, a.epochs, a.seed, strip=bool(a.strip_only))
        return 0
    model = BridgeNet(cfg.model)
    model.load_state_dict(ck["model"])
    head_accuracy(model.eval(), data.make_split(cfg, "test", a.cache))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
