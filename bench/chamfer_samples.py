"""The evaluation's Chamfer / height against the number of surface samples per model.

Each of the first ``--count`` test bridges is decoded, its rows set and fitted as the
evaluation's ``--fit-points`` fits it (``evaluate.set_rows``, ``tree_fit_to_points``),
and measured at each sample count: the fitted model against the true tree, and the
floor — two samplings of the true tree against each other, which lie apart by the
samples' spacing alone (the evaluation's ``chamfer_floor_mean``). Prints a table of the
means over the bridges.

    .venv/bin/python bench/chamfer_samples.py runs/cpu17/last.pt --cache runs/cpu11/data \
        [--count 5] [--samples 100000,300000,1000000,3000000] [--json out.json]
"""

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py" / "python"))

import bridgerecon_rs as rs
from bridgerecon import data
from bridgerecon.evaluate import (
    _surface,
    checkpoint_heads,
    decoded_fitted,
    split_samples,
)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint")
    ap.add_argument("--cache", required=True, help="the test split's cache folder")
    ap.add_argument("--count", type=int, default=5)
    ap.add_argument("--samples", default="100000,300000,1000000,3000000", help="sample counts, comma-separated")
    ap.add_argument("--fit-points", type=int, default=24000)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    counts = [int(x) for x in a.samples.split(",")]
    cfg, heads = checkpoint_heads(a.checkpoint)
    samples = split_samples(cfg, "test", a.count, a.cache)
    data.add_fit_clouds(samples, cfg, a.fit_points)
    per = []
    for c, fitted in decoded_fitted(heads, samples):
        r = {"seed": c["seed"], "fitted": {}, "floor": {}, "seconds": {}}
        with tempfile.TemporaryDirectory() as tmp:
            for n in counts:
                t0 = time.time()
                m = _surface(fitted, n, 1, Path(tmp))
                g = _surface(c["tree_json"], n, 2, Path(tmp))
                g2 = _surface(c["tree_json"], n, 3, Path(tmp))
                r["fitted"][n] = rs.chamfer(m, g)["chamfer"]
                r["floor"][n] = rs.chamfer(g2, g)["chamfer"]
                r["seconds"][n] = time.time() - t0
        per.append(r)
        print(c["seed"], " ".join(f"{n}: {r['fitted'][n]:.4f} / {r['floor'][n]:.4f}" for n in counts), file=sys.stderr, flush=True)
    print(f"\n{len(per)} bridges, Chamfer / height (mean)")
    print("| samples per surface | floor (truth against truth) | fitted models | seconds per bridge |")
    print("|---:|---:|---:|---:|")
    for n in counts:
        fl, fi, sec = (np.mean([r[k][n] for r in per]) for k in ("floor", "fitted", "seconds"))
        print(f"| {n:,} | {fl:.4f} | {fi:.4f} | {sec:.1f} |")
    if a.json:
        Path(a.json).write_text(json.dumps(per, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
