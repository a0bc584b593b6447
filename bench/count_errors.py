"""Which rows hold the component count, on the test split.

Each test bridge's tree is decoded and its rows set from the sample's cloud as the
evaluation and ``reconstruct`` set them (``bridgerecon.evaluate.set_rows``: the
deck's panels, the hangers, the cable fans, the piers, the box's clamp). For every
similar node whose copy count differs from the true tree's at the same path (the same
similar type), the components it adds or takes away are measured by giving it the
true count alone. Prints those rows for the bridges whose count is more than 2 % off,
and how many bridges would be within 2 % with the true counts given to the deck rows
(the first translate-1D along the box), to the translate-2D rows (fans, hangers), to
both, or to every row that differs.

    .venv/bin/python bench/count_errors.py runs/cpu17/last.pt --cache runs/cpu11/data \
        [--split val] [--count 100] [--json out.json]
"""

import argparse
import copy
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py" / "python"))


import bridgerecon_rs as rs
from bridgerecon.evaluate import checkpoint_heads, decoded, set_rows, split_samples


def similar_nodes(node, path="", out=None):
    """{path: similar node}, pre-order (the tree-path syntax of the tree crate)."""
    out = {} if out is None else out
    if node[0] == "split":
        similar_nodes(node[1], path + "/0", out)
        similar_nodes(node[2], path + "/1", out)
    elif node[0] == "similar":
        out[path] = node
        similar_nodes(node[1], path + "/s", out)
    return out


def deck_row(nodes):
    """The first translate-1D along the box (tree::deck_row)."""
    for path, n in nodes.items():
        p = n[2]
        if p["type"] == "translate1d" and abs(p["dir"][0]) >= 0.98 * sum(x * x for x in p["dir"]) ** 0.5:
            return path
    return None


def rows_off(pred: str, truth: str):
    """(path, type, count, true count, components added by the true count)."""
    doc, gt = json.loads(pred), json.loads(truth)
    mine, theirs = similar_nodes(doc["root"]), similar_nodes(gt["root"])
    n = rs.tree_stats(pred)["components"]
    deck = deck_row(mine)
    out = []
    for path, node in mine.items():
        t = theirs.get(path)
        p = node[2]
        if t is None or t[2]["type"] != p["type"] or p.get("count") == t[2].get("count"):
            continue
        fixed = copy.deepcopy(doc)
        similar_nodes(fixed["root"])[path][2]["count"] = t[2]["count"]
        added = rs.tree_stats(json.dumps(fixed))["components"] - n
        kind = "deck" if path == deck else p["type"]
        out.append((path, kind, p["count"], t[2]["count"], added))
    return n, out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint")
    ap.add_argument("--cache", required=True, help="the test split's cache folder")
    ap.add_argument("--count", type=int, default=100, help="test bridges")
    ap.add_argument("--split", choices=["test", "val"], default="test")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    cfg, heads = checkpoint_heads(a.checkpoint)
    per = []
    for c, d in decoded(heads, split_samples(cfg, a.split, a.count, a.cache)):
        if d["root"] is None:
            continue
        pred, _ = set_rows(json.dumps(d["root"]), c)
        n, off = rows_off(pred, c["tree_json"])
        per.append({"seed": c["seed"], "components": n, "truth": c["components"], "rows": off})

    def within(b, give):
        n = b["components"] + sum(r[4] for r in b["rows"] if give(r))
        return abs(n - b["truth"]) <= 0.02 * b["truth"]

    cases = {
        "as set": lambda r: False,
        "deck rows true": lambda r: r[1] == "deck",
        "translate-2D rows true": lambda r: r[1] == "translate2d",
        "both": lambda r: r[1] in ("deck", "translate2d"),
        "every row true": lambda r: True,
    }
    out = {k: sum(within(b, f) for b in per) for k, f in cases.items()}
    for b in per:
        if not within(b, cases["as set"]):
            print(b["seed"], b["components"], "truth", b["truth"])
            for r in b["rows"]:
                print("   ", *r)
    print(f"bridges within 2 % of the true components (of {len(per)}):")
    for k, v in out.items():
        print(f"  {k:24s} {v}")
    if a.json:
        Path(a.json).write_text(json.dumps({"within_2pct": out, "per_bridge": per}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
