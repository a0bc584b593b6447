"""Chamfer at scale: bridgerecon vs scipy cKDTree (workers=-1), pykdtree and Open3D.

Every tool gets the same float64 data (seeded), uniform and bridge-like surface
clusters, for each size per side. Each (tool, data, size) runs in a fresh
subprocess so peak memory (VmHWM, reset after the data is made) is its own.
Prints a markdown table: build, query, total seconds, peak extra memory over the
input arrays (MiB and as a multiple of the inputs' size), and the ratio of scipy's
total to the tool's total (higher is faster).

    .venv/bin/python bench/chamfer_bench.py --sizes 100000,1000000,4000000,10000000 \
        --out bench/results/chamfer.json

Open3D needs `pip install open3d` (and `apt-get install libusb-1.0-0 libgl1`);
a tool that is not installed is reported as such, not silently dropped.
"""

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

TOOLS = ["bridgerecon", "bridgerecon-f64", "scipy", "pykdtree", "open3d"]


def make(kind, n, seed):
    rng = np.random.default_rng(seed)
    if kind == "uniform":
        return rng.uniform(0, 500, (n, 3))
    # bridge-like: points on the same ~400 thin members of a 500 m truss (fixed layout),
    # sampled independently per cloud with 5 cm noise
    k = 400
    g = np.random.default_rng(0)
    a = g.uniform([0, -10, 0], [500, 10, 60], (k, 3))
    d = g.normal(size=(k, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    length = g.uniform(5, 40, k)
    which = rng.integers(0, k, n)
    t = rng.uniform(0, 1, n)
    return a[which] + d[which] * (t * length[which])[:, None] + rng.normal(0, 0.05, (n, 3))


def hwm_kib():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM"):
                return int(line.split()[1])
    return 0


def reset_hwm():
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass


def child(tool, kind, n):
    mods = {"bridgerecon": "bridgerecon_rs", "bridgerecon-f64": "bridgerecon_rs", "scipy": "scipy.spatial",
            "pykdtree": "pykdtree.kdtree", "open3d": "open3d"}
    __import__(mods[tool])  # import cost is not the kernel's memory
    a = make(kind, n, 1)
    b = make(kind, n, 2)
    reset_hwm()
    base = hwm_kib()
    t0 = time.perf_counter()
    if tool.startswith("bridgerecon"):
        import bridgerecon_rs as br
        r = br.chamfer(a, b, thresholds=[0.1], precision="f64" if tool.endswith("f64") else "f32")
        total = time.perf_counter() - t0
        build, query, cd = r["build_seconds"], r["query_seconds"], r["chamfer"]
    elif tool == "scipy":
        from scipy.spatial import cKDTree
        ta = cKDTree(a)
        tb = cKDTree(b)
        build = time.perf_counter() - t0
        da, _ = tb.query(a, workers=-1)
        db, _ = ta.query(b, workers=-1)
        cd = da.mean() + db.mean()
        total = time.perf_counter() - t0
        query = total - build
    elif tool == "pykdtree":
        from pykdtree.kdtree import KDTree
        ta = KDTree(a)
        tb = KDTree(b)
        build = time.perf_counter() - t0
        da, _ = tb.query(a, k=1)
        db, _ = ta.query(b, k=1)
        cd = da.mean() + db.mean()
        total = time.perf_counter() - t0
        query = total - build
    elif tool == "open3d":
        import open3d as o3d
        pa = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(a))
        pb = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(b))
        build = time.perf_counter() - t0  # conversion; the KD-tree is built inside the call
        da = np.asarray(pa.compute_point_cloud_distance(pb))
        db = np.asarray(pb.compute_point_cloud_distance(pa))
        cd = da.mean() + db.mean()
        total = time.perf_counter() - t0
        query = total - build
    else:
        raise SystemExit(f"unknown tool {tool}")
    extra = (hwm_kib() - base) / 1024.0
    inputs = (a.nbytes + b.nbytes) / 2**20
    print(json.dumps({"tool": tool, "kind": kind, "n": n, "build": build, "query": query,
                      "total": total, "extra_mib": extra, "input_mib": inputs, "chamfer": cd}))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="100000,1000000")
    ap.add_argument("--kinds", default="uniform,surface")
    ap.add_argument("--tools", default=",".join(TOOLS))
    ap.add_argument("--out", default=None)
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child[0], args.child[1], int(args.child[2]))
        return
    rows = []
    for kind in args.kinds.split(","):
        for n in [int(s) for s in args.sizes.split(",")]:
            for tool in args.tools.split(","):
                p = subprocess.run([sys.executable, __file__, "--child", tool, kind, str(n)],
                                   capture_output=True, text=True, check=False)
                if p.returncode != 0:
                    err = (p.stderr.strip().splitlines() or ["failed"])[-1]
                    rows.append({"tool": tool, "kind": kind, "n": n, "error": err})
                else:
                    rows.append(json.loads(p.stdout.strip().splitlines()[-1]))
                print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    print(f"machine: {os.cpu_count()} cores; inputs float64; times in seconds; "
          "extra = peak RSS over the inputs; x scipy = scipy total / tool total\n")
    print("| data | points/side | tool | build | query | total | extra MiB | extra / inputs | chamfer | x scipy |")
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        if "error" in r:
            print(f"| {r['kind']} | {r['n']:,} | {r['tool']} | – | – | – | – | – | – | {r['error'][:60]} |")
            continue
        ref = next((x for x in rows if x.get("tool") == "scipy" and x["kind"] == r["kind"] and x["n"] == r["n"] and "total" in x), None)
        ratio = f"{ref['total'] / r['total']:.2f}" if ref else "–"
        print(f"| {r['kind']} | {r['n']:,} | {r['tool']} | {r['build']:.3f} | {r['query']:.3f} | {r['total']:.3f} | "
              f"{r['extra_mib']:.0f} | {r['extra_mib'] / r['input_mib']:.2f} | {r['chamfer']:.6f} | {ratio} |")
    if args.out:
        os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
        with open(args.out, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
