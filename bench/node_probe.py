"""Can the node classifier read a node's type from its teacher-forced code?

The trained encoder and split / similar heads of a checkpoint give every node of the
true trees its code (teacher forcing, as training does). A fresh classifier of the given
hidden width is trained on the training split's codes (the checkpoint's networks
frozen) and scored on the test split's, beside the checkpoint's own node classifier on
the same codes. ``--with-root`` also gives the probe the tree's root code (is what the
deep nodes miss still in the root?).

    .venv/bin/python bench/node_probe.py runs/cpu11/last.pt --cache runs/cpu11/data \
        [--hidden 128] [--with-root] [--train-count 1000] [--layers 1] [--raw]
"""

import argparse
import sys
from pathlib import Path

import torch
import torch.nn.functional as F

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py" / "python"))

from bridgerecon import data
from bridgerecon.config import config_from_dict
from bridgerecon.models import BridgeNet


@torch.no_grad()
def node_codes(model, samples, cfg, batch=16):
    """(codes (N, 128), root codes (N, 128), types (N,), depths (N,)) of every true node."""
    out_c, out_r, out_t, out_d = [], [], [], []
    for s in range(0, len(samples), batch):
        chunk = samples[s : s + batch]
        b = data.collate(chunk)
        codes, _ = model.encoder.encode(
            b["views"], b["points"], b.get("probes"), b.get("profile"), b.get("strip")
        )
        trees = b["trees"]
        level = [(k, 0) for k in range(len(trees))]
        cur, depth = codes, 0
        while level:
            types = [int(trees[k]["type"][i]) for k, i in level]
            out_c.append(cur)
            out_r.append(codes[[k for k, _ in level]])
            out_t += types
            out_d += [depth] * len(level)
            nxt, nxt_codes = [], []
            sel = [j for j, t in enumerate(types) if t == 0]
            if sel:
                left, right = model.split(cur[sel])
                nxt_codes += [left, right]
                for side in (0, 1):
                    nxt += [(level[j][0], trees[level[j][0]]["children"][level[j][1]][side]) for j in sel]
            sel = [j for j, t in enumerate(types) if t == 1]
            if sel:
                child, _ = model.similar(cur[sel])
                nxt_codes.append(child)
                nxt += [(level[j][0], trees[level[j][0]]["children"][level[j][1]][0]) for j in sel]
            level = nxt
            cur = torch.cat(nxt_codes) if nxt_codes else cur[:0]
            depth += 1
    return torch.cat(out_c), torch.cat(out_r), torch.tensor(out_t), torch.tensor(out_d)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint")
    ap.add_argument("--cache", required=True, help="the run's data folder (train.pt, test.pt)")
    ap.add_argument("--hidden", type=int, default=128)
    ap.add_argument("--with-root", action="store_true")
    ap.add_argument("--train-count", type=int, default=1000, help="training bridges whose codes train the probe")
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--layers", type=int, default=2, help="hidden layers of the probe (1: as models.NodeClassifier)")
    ap.add_argument("--raw", action="store_true", help="no standardisation of the codes (as the model reads them)")
    a = ap.parse_args()
    torch.manual_seed(a.seed)
    torch.set_num_threads(2)
    ck = torch.load(a.checkpoint, weights_only=False)
    cfg = config_from_dict(ck["config"], a.checkpoint)
    model = BridgeNet(cfg.model).eval()
    model.load_state_dict(ck["model"])
    train = data.make_split(cfg, "train", a.cache)[: a.train_count]
    test = data.make_split(cfg, "test", a.cache)
    xc, xr, yt, _ = node_codes(model, train, cfg)
    tc, tr, tt, td = node_codes(model, test, cfg)
    with torch.no_grad():
        own = (model.node_cls(tc).argmax(1) == tt).float()
    x = torch.cat([xc, xr], 1) if a.with_root else xc
    t = torch.cat([tc, tr], 1) if a.with_root else tc
    mu, sd = x.mean(0), x.std(0) + 1e-6
    if a.raw:
        mu, sd = torch.zeros_like(mu), torch.ones_like(sd)
    layers, width = [], x.shape[1]
    for _ in range(a.layers):
        layers += [torch.nn.Linear(width, a.hidden), torch.nn.ReLU()]
        width = a.hidden
    probe = torch.nn.Sequential(*layers, torch.nn.Linear(width, 3))
    opt = torch.optim.Adam(probe.parameters(), 1e-3)
    n = len(x)
    for ep in range(a.epochs):
        perm = torch.randperm(n)
        for s in range(0, n, 256):
            i = perm[s : s + 256]
            loss = F.cross_entropy(probe((x[i] - mu) / sd), yt[i])
            opt.zero_grad()
            loss.backward()
            opt.step()
        if ep % 10 == 9 or ep == a.epochs - 1:
            with torch.no_grad():
                acc = (probe((t - mu) / sd).argmax(1) == tt).float()
            print(f"epoch {ep + 1}: probe test node accuracy {acc.mean():.4f} "
                  f"(checkpoint's classifier {own.mean():.4f}) on {len(tt)} nodes")
    print("| depth | nodes | classifier | probe |\n|---:|---:|---:|---:|")
    for d in sorted(set(td.tolist())):
        m = td == d
        print(f"| {d} | {int(m.sum())} | {own[m].mean():.3f} | {acc[m].mean():.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
