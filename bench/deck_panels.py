"""The deck's panel count read off its strip, against the truth, by family.

    .venv/bin/python bench/deck_panels.py runs/cpu11/data/test.pt [--count N] [--json out.json]

For each cached sample (a training-data cache: ``data.make_split``'s ``*.pt``), the
true tree's panel row is given the panel count and length that the sample's deck strip
shows (``bridgerecon_rs.tree_set_deck_panels``, what recon and the evaluation do to a
decoded tree), and the count set is compared with the true one: the estimator alone,
whatever the decoder gives. Prints a table per family (exact, within 2 %, median
relative error, how the deck's end was placed) and the panel length's error.
"""

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py" / "python"))

import bridgerecon_rs as rs
from bridgerecon import data


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("cache", help="a cached split (e.g. runs/cpu11/data/test.pt)")
    ap.add_argument("--count", type=int, default=None, help="the first N samples")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    samples = torch.load(a.cache, weights_only=False)["samples"]
    if a.count is not None:
        samples = samples[: a.count]
    fams = data.ATTRIBUTES["family"]
    rows: dict[str, list[dict]] = {}
    for s in samples:
        if s.get("strip") is None or not np.size(s["strip"]):
            raise SystemExit(f"{a.cache}: sample {s['seed']} has no deck strip")
        doc = json.loads(s["tree_json"])
        _, info = rs.tree_set_deck_panels(
            doc, np.asarray(s["strip"], dtype=np.float32).ravel().tolist(), s["obb"]
        )
        f = int(s["attributes"][0])
        fam = fams[f] if f >= 0 else "?"
        r = {"seed": s["seed"], "found": info is not None}
        if info is not None:
            node = doc["root"]  # the true row, at the path the estimate set
            for step in info["path"].strip("/").split("/"):
                node = node[1] if step in ("0", "s") else node[2]
            n_true = int(node[2]["count"])
            d_true = float(node[2]["distance"]) * float(doc["obb"]["dz"])
            r.update(
                true=n_true,
                set=int(info["count"][1]),
                end=info["end"],
                period_rel_error=abs(info["period_m"] - d_true) / d_true,
            )
        rows.setdefault(fam, []).append(r)
    print("| family | bridges | counted | exact | within 2 % | median relative error | "
          "panel length within 0.5 % | deck ends (cable-stayed / suspension / uncovered) |")
    print("|---|---:|---:|---:|---:|---:|---:|---|")
    out = {}
    for fam, v in sorted(rows.items()):
        got = [r for r in v if r["found"]]
        n = len(v)
        rel = np.array([abs(r["set"] - r["true"]) / r["true"] for r in got])
        ends = Counter(r["end"] for r in got)
        out[fam] = {
            "bridges": n,
            "counted": len(got),
            "exact": float(np.sum(rel == 0) / n),
            "within_2pct": float(np.sum(rel <= 0.02) / n),
            "median_rel_error": float(np.median(rel)) if len(rel) else None,
            "period_within_0.5pct": float(
                np.mean([r["period_rel_error"] <= 0.005 for r in got]) if got else 0.0
            ),
            "ends": dict(ends),
        }
        o = out[fam]
        print(
            f"| {fam} | {n} | {len(got)} | {o['exact']:.2f} | {o['within_2pct']:.2f} | "
            f"{o['median_rel_error'] if o['median_rel_error'] is not None else float('nan'):.3f} | "
            f"{o['period_within_0.5pct']:.2f} | {ends['cable_stayed']} / {ends['suspension']} / "
            f"{ends['uncovered']} |"
        )
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
