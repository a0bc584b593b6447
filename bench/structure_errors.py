"""Where free decoding departs from the true structure, on the test split.

For each test bridge the decoded tree and the true tree are walked together from the
root; at each node where they first differ (node type, similar type or shape kind;
the subtree below is not walked) the true node's path, its label and the decoded
label are recorded. Prints the departures grouped by (family, true label → decoded
label, depth), how many bridges miss the exact structure by one departure only, and
which departures those are.

    .venv/bin/python bench/structure_errors.py runs/cpu11/last.pt --cache runs/cpu10/data \
        [--json out.json]
"""

import argparse
import collections
import json
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py" / "python"))

import bridgerecon_rs as rs
from bridgerecon import data
from bridgerecon.config import config_from_dict
from bridgerecon.evaluate import TorchHeads, _test_split, decode, encoder_inputs
from bridgerecon.models import BridgeNet


def label(n) -> str:
    if n[0] == "split":
        return "split"
    if n[0] == "similar":
        return f"similar:{n[2]['type']}"
    return f"shape:{n[1]['type']}"


def departures(pred, gt, path="r", depth=0, out=None):
    """(path, depth, true label, decoded label) where the two trees first differ."""
    out = [] if out is None else out
    lp, lg = label(pred), label(gt)
    if lp != lg:
        out.append((path, depth, lg, lp))
        return out
    if gt[0] == "split":
        departures(pred[1], gt[1], path + "/0", depth + 1, out)
        departures(pred[2], gt[2], path + "/1", depth + 1, out)
    elif gt[0] == "similar":
        departures(pred[1], gt[1], path + "/s", depth + 1, out)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint")
    ap.add_argument("--count", type=int, default=None, help="test bridges (default: the config's)")
    ap.add_argument("--cache", default=None, help="the run's data folder (test.pt cache)")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    torch.set_num_threads(1)
    ck = torch.load(a.checkpoint, weights_only=False)
    cfg = config_from_dict(ck["config"], a.checkpoint)
    model = BridgeNet(cfg.model).eval()
    model.load_state_dict(ck["model"])
    heads = TorchHeads(model)
    samples = _test_split(cfg, a.count, a.cache)
    per = []
    for s in range(0, len(samples), 16):
        chunk = samples[s : s + 16]
        codes, *_ = heads("encoder", *encoder_inputs(chunk))
        for c, d in zip(chunk, decode(heads, codes)):
            fam = data.ATTRIBUTES["family"][int(c["attributes"][0])] if "attributes" in c else "?"
            gt = rs.tree_from_json(c["tree_json"])["root"]
            deps = departures(d["root"], gt) if d["root"] is not None else [("r", 0, "?", "error")]
            per.append({"seed": c["seed"], "family": fam, "departures": deps})
    groups = collections.Counter()
    single = collections.Counter()
    for r in per:
        for p, depth, lg, lp in r["departures"]:
            groups[(r["family"], f"{lg} -> {lp}", depth)] += 1
        if len(r["departures"]) == 1:
            _, depth, lg, lp = r["departures"][0]
            single[(r["family"], f"{lg} -> {lp}", depth)] += 1
    n = len(per)
    exact = sum(not r["departures"] for r in per)
    one = sum(len(r["departures"]) == 1 for r in per)
    print(f"{n} test bridges: exact structure {exact}, one departure {one}, "
          f"two {sum(len(r['departures']) == 2 for r in per)}, more {sum(len(r['departures']) > 2 for r in per)}")
    print("\n| family | true -> decoded | depth | departures | bridges with it alone |\n|---|---|---:|---:|---:|")
    for (fam, what, depth), k in sorted(groups.items(), key=lambda kv: -kv[1])[:40]:
        print(f"| {fam} | {what} | {depth} | {k} | {single.get((fam, what, depth), 0)} |")
    if a.json:
        Path(a.json).write_text(json.dumps(per, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
