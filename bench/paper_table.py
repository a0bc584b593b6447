"""The paper's Table (§3.3) on held-out synthetic bridges.

For each bridge of a held-out set (generated with `synth --preset test`, never
trained on) this compares, against the ground-truth surface samples
(`labels/gt_points.ply`):

* dense point cloud — `dense/fused.ply` cropped to the ground-truth box (the region
  of interest; the raw cloud is mostly terrain);
* Poisson — Open3D screened Poisson on that cropped cloud, the same settings for
  every bridge (normals from 30 neighbours oriented towards +z, depth 9, the
  lowest-density 5 % of vertices removed), sampled by area;
* bridgerecon — `bridgerecon-cli reconstruct` with the given model bundle, its
  `model.glb` sampled by area (skipped with a note when no model is given);
* bridgerecon (true box) — the same with `--obb labels/obb.json`: the ground-truth
  box instead of the box networks' (separates the box's error from the tree's);
* ground truth — the ground-truth mesh sampled by area (the sampling floor).

Columns: Chamfer (metres, Euclidean: mean A→B + mean B→A), Chamfer / bridge height
(the box's dz), number of components, data size (the paper's count: 3 per point,
3 per vertex and 3 per face, 8 per cuboid, 7 per cylinder).

    .venv/bin/python bench/paper_table.py --count 20 --seed 0 --out bench/results/table \
        [--model models/default]

writes TABLE.md and TABLE.json under --out.
"""

import argparse
import json
import subprocess
import sys
from pathlib import Path

import bridgerecon_rs as br
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CLI = ROOT / "target" / "release" / "bridgerecon-cli"
SAMPLES = 300_000


def mesh_samples(v, f, seed):
    return br.sample_surface(np.asarray(v, float), np.asarray(f, np.int64), SAMPLES, seed)


def poisson(points):
    import open3d as o3d
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    pc.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(30))
    pc.orient_normals_to_align_with_direction([0.0, 0.0, 1.0])
    mesh, dens = o3d.geometry.TriangleMesh.create_from_point_cloud_poisson(pc, depth=9)
    dens = np.asarray(dens)
    mesh.remove_vertices_by_mask(dens < np.quantile(dens, 0.05))
    return np.asarray(mesh.vertices), np.asarray(mesh.triangles)


def row(name, pts, gt, height, components, size):
    r = br.chamfer(pts, gt, thresholds=[0.1], precision="f32")
    return {"method": name, "chamfer_m": r["chamfer"], "chamfer_over_height": r["chamfer"] / height,
            "components": components, "data_size": size}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--count", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--preset", default="test", help="synth preset of the bridges (default: test, never trained on)")
    ap.add_argument("--data", default=None, help="existing synth --preset test folder (default: generate under --out)")
    ap.add_argument("--model", default=None)
    ap.add_argument("--out", default="bench/results/table")
    ap.add_argument("--reuse", default=None, help="an earlier TABLE.json of the same --data: its dense, Poisson and "
                    "ground-truth rows are taken as they are (they do not depend on the model)")
    ap.add_argument("--cli", default=str(CLI), help="the bridgerecon-cli binary (default: target/release)")
    ap.add_argument("--no-true-box", action="store_true",
                    help="skip the diagnostic row that reconstructs with the true box (halves the time)")
    ap.add_argument("--true-box-only", action="store_true",
                    help="only the diagnostic row with the true box (e.g. to measure what a given box changes)")
    ap.add_argument("--bridges", default=None,
                    help="only these bridges of the set, e.g. \"0,6,19\" (indices; default: all --count)")
    ap.add_argument("--reconstruct-args", default="", help="extra reconstruct arguments, e.g. \"--no-fit\"")
    a = ap.parse_args()
    cli = a.cli
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    data = Path(a.data) if a.data else out / "data"
    subprocess.run([cli, "synth", "--out", str(data), "--count", str(a.count), "--seed", str(a.seed),
                    "--preset", a.preset], check=True)
    rows = []
    reused = json.loads(Path(a.reuse).read_text()) if a.reuse else []
    only = sorted({int(b) for b in a.bridges.split(",")}) if a.bridges else range(a.count)
    if any(not 0 <= i < a.count for i in only):
        ap.error(f"--bridges must lie in 0..{a.count - 1}")
    for i in only:
        ws = data / f"sample_{i:06d}"
        labels = ws / "labels"
        obb = json.loads((labels / "obb.json").read_text())
        box = [obb[k] for k in ["tx", "ty", "rz", "dx", "dy", "tz", "dz"]]
        gt = br.read_points(labels / "gt_points.ply")["positions"]
        tree = (labels / "tree.json").read_text()
        gst = br.tree_stats(tree)
        dense = br.obb_crop(br.read_points(ws / "dense" / "fused.ply")["positions"], box)
        gv, gf = br.read_mesh(labels / "gt_mesh.ply")
        old = [dict(r) for r in reused if r["bridge"] == i and not r["method"].startswith("bridgerecon")]
        if len(old) == 3:
            bridge = old
        else:
            bridge = [row("dense point cloud", dense, gt, obb["dz"], None, 3 * len(dense))]
            try:
                v, f = poisson(dense)
                bridge.append(row("Poisson (Open3D)", mesh_samples(v, f, i), gt, obb["dz"], None,
                                  3 * len(v) + 3 * len(f)))
            except ImportError:
                bridge.append({"method": "Poisson (Open3D)", "error": "open3d is not installed (pip install open3d)"})
            bridge.append(row("ground truth", mesh_samples(gv, gf, i), gt, obb["dz"], gst["components"],
                              gst["data_size"]))
        if a.model:
            runs = [("bridgerecon", []), ("bridgerecon (true box)", ["--obb", str(labels / "obb.json")])]
            if a.no_true_box and a.true_box_only:
                ap.error("--no-true-box and --true-box-only exclude each other")
            for name, extra in runs[:1] if a.no_true_box else runs[1:] if a.true_box_only else runs:
                rec = out / "recon" / f"sample_{i:06d}{'_truebox' if extra else ''}"
                p = subprocess.run([cli, "reconstruct", str(ws), "--out", str(rec), "--model", a.model, *extra,
                                    *a.reconstruct_args.split()],
                                   capture_output=True, text=True, check=False)
                if p.returncode == 0:
                    mv, mf = br.read_mesh(rec / "model.glb")
                    st = br.tree_stats((rec / "tree.json").read_text())
                    r = row(name, mesh_samples(mv, mf, i), gt, obb["dz"], st["components"], st["data_size"])
                    r["box_iou"] = float(br.obb_iou(json.loads((rec / "report.json").read_text())["obb"], box))
                    bridge.insert(-1, r)
                else:
                    bridge.insert(-1, {"method": name, "error": p.stderr.strip().splitlines()[-1:]})
        for r in bridge:
            r["bridge"] = i
        rows.extend(bridge)
        print(json.dumps(bridge), file=sys.stderr, flush=True)
    (out / "TABLE.json").write_text(json.dumps(rows, indent=1))
    lines = ["| bridge | method | Chamfer (m) | Chamfer / height | components | data size |", "|---:|---|---:|---:|---:|---:|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['bridge']} | {r['method']} | error: {r['error']} | | | |")
            continue
        c = "–" if r["components"] is None else f"{r['components']:,}"
        lines.append(f"| {r['bridge']} | {r['method']} | {r['chamfer_m']:.3f} | {r['chamfer_over_height']:.4f} | {c} | {r['data_size']:,} |")
    methods = sorted({r["method"] for r in rows if "error" not in r})
    lines += ["", "| method | mean Chamfer (m) | mean Chamfer / height | mean data size |", "|---|---:|---:|---:|"]
    for m in methods:
        rs = [r for r in rows if r["method"] == m and "error" not in r]
        lines.append(f"| {m} | {np.mean([r['chamfer_m'] for r in rs]):.3f} | {np.mean([r['chamfer_over_height'] for r in rs]):.4f} | {np.mean([r['data_size'] for r in rs]):,.0f} |")
    # the goals, bridge by bridge
    by = {}
    for r in rows:
        by.setdefault(r["bridge"], {})[r["method"]] = r
    for m in ("bridgerecon", "bridgerecon (true box)"):
        ok = [b for b in by.values() if m in b and "error" not in b[m]]
        if not ok:
            continue
        pois = [b for b in ok if "error" not in b.get("Poisson (Open3D)", {"error": 1})]
        beats = sum(b[m]["chamfer_m"] < b["Poisson (Open3D)"]["chamfer_m"] for b in pois)
        count = sum(abs(b[m]["components"] - b["ground truth"]["components"]) <= 0.02 * b["ground truth"]["components"]
                    for b in ok)
        small = sum(b[m]["data_size"] < 0.1 * b["dense point cloud"]["data_size"] for b in ok)
        iou = np.mean([b[m]["box_iou"] for b in ok])
        lines += ["", (f"{m}: ran on {len(ok)} of {len(by)} bridges; beats Poisson's Chamfer on {beats} of {len(pois)}; "
                  f"component count within 2% on {count} of {len(ok)}; data size < 10% of the dense cloud's on "
                  f"{small} of {len(ok)}; mean box IoU {iou:.3f}")]
    (out / "TABLE.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
