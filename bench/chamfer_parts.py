"""Which parts hold the fitted models' Chamfer / height, on the test split.

Each test bridge's tree is decoded, its rows set from the sample's cloud and fitted to
it as the evaluation's ``--fit-points`` fits it (``bridgerecon.evaluate.set_rows`` and
``tree_fit_to_points``, the rows read kept). The fitted model and the true tree are
written as meshes (``export_tree``: each face carries its component, each component its
family), sampled by area, and the Chamfer (mean model → truth + mean truth → model, in
box heights) split by the true tree's families: a model point's distance counts for the
family of the true point nearest it (``model→``: parts that are where nothing is, or
misplaced; a decoded component carries only its shape kind), a true point's for its
own component's (``→truth``: parts missing or misplaced). The two columns' sums
over the families are the bridge's Chamfer / height. Prints the mean over the bridges
per family, and the same over the exact-structure trees.

    .venv/bin/python bench/chamfer_parts.py runs/cpu17/last.pt --cache runs/cpu11/data \
        [--count 100] [--fit-points 24000] [--json out.json]
"""

import argparse
import collections
import csv
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import plyfile
from scipy.spatial import cKDTree

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py" / "python"))

import bridgerecon_rs as rs
from bridgerecon import data
from bridgerecon.evaluate import (
    IDENTITY_OBB,
    checkpoint_heads,
    decoded_fitted,
    split_samples,
)

SAMPLES = 100_000


def labelled_surface(tree: str, n: int, seed: int, tmp: Path):
    """``n`` points on the tree's surface by area (local units) and each one's family."""
    ply, table = tmp / "m.ply", tmp / "c.csv"
    rs.export_tree(tree, IDENTITY_OBB, ply=str(ply), csv=str(table))
    p = plyfile.PlyData.read(str(ply))
    v = np.stack([p["vertex"][k] for k in "xyz"], axis=1)
    faces = p["face"].data
    comp = np.asarray(faces["component"])
    fam_of = {}
    with open(table) as f:
        for r in csv.DictReader(f):
            fam_of[int(r["id"])] = r["family"]
    tri = np.concatenate([np.asarray(t[:3])[None] for t in faces["vertex_indices"]])
    a, b, c = v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(tri), size=n, p=area / area.sum())
    u, w = rng.random(n), rng.random(n)
    flip = u + w > 1
    u[flip], w[flip] = 1 - u[flip], 1 - w[flip]
    pts = a[pick] + u[:, None] * (b[pick] - a[pick]) + w[:, None] * (c[pick] - a[pick])
    fams = np.array([fam_of.get(int(k), "?") for k in comp[pick]])
    return pts, fams


def parts(model: str, truth: str, tmp: Path) -> dict[str, list[float]]:
    """{family: [model→ share, →truth share]} of the Chamfer (box heights)."""
    a, _ = labelled_surface(model, SAMPLES, 1, tmp)
    g, fg = labelled_surface(truth, SAMPLES, 2, tmp)
    da, near = cKDTree(g).query(a)
    dg, _ = cKDTree(a).query(g)
    out: dict[str, list[float]] = collections.defaultdict(lambda: [0.0, 0.0])
    # a model point counts for the family of the true point nearest it (a decoded
    # tree's components carry their shape kind only)
    fa = fg[near]
    for f in np.unique(fa):
        out[str(f)][0] = float(da[fa == f].sum() / len(a))
    for f in np.unique(fg):
        out[str(f)][1] = float(dg[fg == f].sum() / len(g))
    return dict(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint")
    ap.add_argument("--cache", required=True, help="the test split's cache folder")
    ap.add_argument("--count", type=int, default=100)
    ap.add_argument("--fit-points", type=int, default=24000)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    cfg, heads = checkpoint_heads(a.checkpoint)
    samples = split_samples(cfg, "test", a.count, a.cache)
    data.add_fit_clouds(samples, cfg, a.fit_points)
    per = []
    for c, fitted in decoded_fitted(heads, samples):
        exact = bool(rs.tree_compare(fitted, c["tree_json"])["structure_match"])
        with tempfile.TemporaryDirectory() as tmp:
            p = parts(fitted, c["tree_json"], Path(tmp))
        per.append({"seed": c["seed"], "exact": exact, "parts": p, "total": sum(x + y for x, y in p.values())})
        print(c["seed"], f"{per[-1]['total']:.4f}", flush=True, file=sys.stderr)

    def table(rows, title):
        fam = collections.defaultdict(lambda: [0.0, 0.0])
        for r in rows:
            for f, (x, y) in r["parts"].items():
                fam[f][0] += x / len(rows)
                fam[f][1] += y / len(rows)
        total = sum(x + y for x, y in fam.values())
        print(f"\n{title}: {len(rows)} bridges, Chamfer / height {total:.4f}")
        print("| family | model -> | -> truth | both | share |")
        print("|---|---:|---:|---:|---:|")
        for f, (x, y) in sorted(fam.items(), key=lambda kv: -(kv[1][0] + kv[1][1])):
            print(f"| {f} | {x:.4f} | {y:.4f} | {x + y:.4f} | {(x + y) / total:.2f} |")
        return {f: v for f, v in fam.items()}

    out = {"all": table(per, "all"), "exact": table([r for r in per if r["exact"]], "exact structure")}
    if a.json:
        Path(a.json).write_text(json.dumps({**out, "per_bridge": per}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
