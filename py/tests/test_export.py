"""export bindings: files checked by independent readers (trimesh, plyfile, csv)."""

import csv
import math
import os

import bridgerecon_rs as br
import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")


def tree_doc(with_obb=True):
    chord = ["shape", {"type": "cuboid", "a": [-2.5, -0.2, -0.3], "b": [-2.0, -0.2, -0.3],
                       "w": 0.05, "h": 0.08, "family": "chord"}]
    cable = ["shape", {"type": "cylinder", "a": [-1.0, -0.15, -0.25], "b": [0.0, -0.15, 0.4],
                       "r": 0.01, "family": "cable"}]
    deck = ["shape", {"type": "cuboid", "a": [-3, 0, -0.35], "b": [3, 0, -0.35],
                      "w": 0.5, "h": 0.05, "family": "deck"}]
    root = ["split",
            ["split",
             ["similar", chord, {"type": "translate1d", "count": 10, "distance": 0.5, "dir": [1, 0, 0]}],
             ["similar", cable, {"type": "reflect", "offset": 0.0, "normal": [1, 0, 0]}]],
            deck]
    doc = {"format": "bridgerecon-tree", "version": 1, "root": root}
    if with_obb:
        doc["obb"] = {"tx": 10.0, "ty": -5.0, "rz": 0.3, "dx": 120, "dy": 12, "tz": 30, "dz": 20}
    return doc


def test_glb_loads_in_trimesh_with_node_names(tmp_path):
    glb = tmp_path / "m.glb"
    out = br.export_tree(tree_doc(), glb=str(glb), csv=str(tmp_path / "c.csv"))
    assert out["components"] == 13
    assert out["glb_bytes"] == os.path.getsize(glb)
    scene = trimesh.load(str(glb), force="scene")
    geom_nodes = scene.graph.nodes_geometry
    assert len(geom_nodes) == 13
    assert sorted(geom_nodes) == sorted(out["names"])
    assert "chord /0/0/s#3" in geom_nodes
    # Family meshes share one unit geometry per primitive kind: 3 (kind, family) meshes.
    assert len(scene.geometry) == 3
    # glTF is y-up: the deck (world z = 30 + 20 * -0.35 = 23 m) sits at y ≈ 23 in the scene.
    t, geom_name = scene.graph["deck /1"]
    deck = scene.geometry[geom_name].copy()
    deck.apply_transform(t)
    assert deck.bounds[:, 1].mean() == pytest.approx(23.0, abs=0.6)
    assert deck.volume == pytest.approx(120 * 10 * 1, rel=1e-4)  # 6·20 m × 0.5·20 × 0.05·20
    # The table agrees.
    with open(tmp_path / "c.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 13
    deck_row = next(r for r in rows if r["family"] == "deck")
    assert float(deck_row["volume"]) == pytest.approx(1200.0)
    assert float(deck_row["length"]) == pytest.approx(120.0)


def test_obj_and_ply_read_back(tmp_path):
    from plyfile import PlyData
    br.export_tree(tree_doc(), obj=str(tmp_path / "m.obj"), ply=str(tmp_path / "m.ply"),
                   cylinder_segments=16)
    ply = PlyData.read(str(tmp_path / "m.ply"))
    comp = np.asarray(ply["face"]["component"])
    assert sorted(set(comp.tolist())) == list(range(13))
    # Cuboids have 12 faces, cylinders 4·16.
    counts = np.bincount(comp)
    assert sorted(set(counts.tolist())) == [12, 64]
    # OBJ: parsed here (trimesh merges OBJ objects into one mesh): per-object volumes.
    verts, groups = [], {}
    name = None
    for line in (tmp_path / "m.obj").read_text().splitlines():
        if line.startswith("o "):
            name = line[2:]
            groups[name] = []
        elif line.startswith("v "):
            verts.append([float(x) for x in line.split()[1:]])
        elif line.startswith("f "):
            groups[name].append([int(x) - 1 for x in line.split()[1:]])
    verts = np.asarray(verts)
    assert len(groups) == 13 and "chord_/0/0/s@3" in groups
    total = 0.0
    for faces in groups.values():
        m = trimesh.Trimesh(verts, np.asarray(faces), process=False)
        assert m.is_watertight and m.volume > 0
        total += m.volume
    chord = 10 * (10 * 1.0 * 1.6)
    cable = 2 * math.pi * 0.2 ** 2 * 20 * math.hypot(1.0, 0.65)
    deck = 1200.0
    assert total == pytest.approx(chord + cable + deck, rel=2e-2)


def test_viewer_page_is_self_contained(tmp_path):
    html = tmp_path / "m.html"
    br.export_tree(tree_doc(), html=str(html), title="demo")
    text = html.read_text(encoding="utf-8")
    assert "<title>demo</title>" in text
    assert "http://" not in text.split("<script>")[0]
    assert 'id="br-glb"' in text and "__BR_" not in text


def test_missing_obb_zero_length_and_bad_names_are_errors(tmp_path):
    with pytest.raises(br.InvalidInputError, match="no OBB"):
        br.export_tree(tree_doc(with_obb=False), glb=str(tmp_path / "x.glb"))
    assert not (tmp_path / "x.glb").exists()
    # Works when the OBB is given separately.
    out = br.export_tree(tree_doc(with_obb=False), [0, 0, 0, 100, 10, 0, 10], glb=str(tmp_path / "x.glb"))
    assert out["components"] == 13
    bad = {"format": "bridgerecon-tree", "version": 1, "obb": [0, 0, 0, 1, 1, 0, 1],
           "root": ["shape", {"type": "cuboid", "a": [0, 0, 0], "b": [0, 0, 0], "w": 1, "h": 1}]}
    bad["obb"] = {"tx": 0, "ty": 0, "rz": 0, "dx": 1, "dy": 1, "tz": 0, "dz": 1}
    with pytest.raises(br.BridgeReconError):
        br.export_tree(bad, glb=str(tmp_path / "z.glb"))
    assert not (tmp_path / "z.glb").exists()
    ctrl = tree_doc()
    ctrl["root"][2][1]["family"] = "deck\u0007"
    with pytest.raises(br.InvalidInputError, match="control character"):
        br.export_tree(ctrl, glb=str(tmp_path / "n.glb"))
    with pytest.raises(br.InvalidInputError, match="UTF-8"):
        br.export_tree(tree_doc(), html=os.fsdecode(bytes(tmp_path) + b"/v\xff.html"))


def test_marching_cubes_sphere_is_watertight_and_near_analytic():
    n, r = 40, 0.8
    c = (np.arange(n) + 0.5) / n * 2 - 1  # voxel centres in [-1, 1]
    z, y, x = np.meshgrid(c, c, c, indexing="ij")  # (nz, ny, nx), x fastest
    field = (r - np.sqrt(x**2 + y**2 + z**2)).astype(np.float32)
    v, f = br.marching_cubes(field, [-1, -1, -1], [1, 1, 1], iso=0.0)
    assert v.dtype == np.float64 and f.dtype == np.uint32
    mesh = trimesh.Trimesh(v, f, process=False)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume == pytest.approx(4 / 3 * math.pi * r**3, rel=0.01)
    assert mesh.area == pytest.approx(4 * math.pi * r**2, rel=0.01)
    # Anisotropic: only x is occupied in a half-box -> the surface sits at x = 0.
    occ = np.zeros((4, 5, 6), np.float32)
    occ[:, :, :3] = 1.0
    v, f = br.marching_cubes(occ, [0, 0, 0], [6, 5, 4])
    assert v[:, 0].max() == pytest.approx(3.0)
    with pytest.raises(br.InvalidInputError):
        br.marching_cubes(occ, [0, 0, 0], [0, 5, 4])
