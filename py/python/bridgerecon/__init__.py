"""bridgerecon: the Python face of the project (training, evaluation, entry points).

Geometry comes from :mod:`bridgerecon_rs`; nothing here re-implements a kernel.
"""

from pathlib import Path

import bridgerecon_rs as _rs

__version__ = _rs.__version__
BridgeReconError = _rs.BridgeReconError


def convert_colmap(src, dst, fmt="binary"):
    """Reads the COLMAP sparse model in ``src`` (text or binary) and writes it to
    ``dst`` as ``fmt`` ("text" or "binary") with bridgerecon's writer."""
    _rs.convert_colmap(str(Path(src)), str(Path(dst)), fmt)


DEFAULT_MODEL = Path(__file__).resolve().parents[3] / "models" / "default"


def reconstruct(workspace, out, model=None, *, views=None, points=None, obb="learned",
                num_points=None, seed=0, mask_points=None, fit=True, fit_evaluations=None, tighten=True,
                search=True, ground=True, refine_box=True, irregular_faces=128,
                compare_boxes=True, snap_angle=0.2, refine_length=True, second_fit=False,
                duplicate_tolerance=0.02, fill=True, snap_reflect_angle=0.8):
    """Reconstructs a component model from a COLMAP workspace — the same Rust pipeline
    as ``bridgerecon-cli reconstruct``.

    Writes ``out/model.glb``, ``tree.json``, ``components.csv``, ``viewer.html`` and
    ``report.json`` (nothing appears unless the run completes) and returns the report
    as a dict. ``model`` defaults to the project's ``models/default`` bundle;
    ``points`` is a PLY/LAS/LAZ file used when the workspace has no
    ``dense/fused.ply``; ``obb`` is ``"learned"``, ``"classical"`` or a box JSON
    file. ``fit=False`` keeps the decoder's numbers (no fit of the tree to the
    cropped cloud); ``fit_evaluations`` bounds the fit's cost evaluations;
    ``tighten=False`` keeps an estimated box as estimated (not shrunk to its points);
    ``refine_box=False`` keeps its yaw and tightened width (not turned onto the
    points above the ground and set to their width across); ``refine_length=False``
    keeps its length (not grown along the bridge to where the deck's points end);
    ``search=False`` keeps the decoded structure (no runner-up node types tried where
    the node classifier was unsure, no parts pruned; ``fill=False`` for no parts added);
    ``ground=False`` fits the model
    to every cropped point, the terrain under the bridge too; ``irregular_faces``
    bounds the triangles of the mesh each irregular shape (a tower) is given from its
    occupancy grid (0 keeps the grids); ``compare_boxes=False`` makes the model for the
    refined box only (by default the tightened box's model is made too and the one
    closer to the cloud kept); decoded translation directions and reflection normals
    within ``snap_angle`` radians of a box axis are turned onto it (0 keeps them), and
    reflection normals within ``snap_reflect_angle`` (0.96 = acos(1/√3) or more: every normal onto
    its nearest axis, a bridge's mirror planes being its box's);
    ``second_fit=True`` fits the decoded tree a second time with its members' sections grown at
    most 4 times, searches both and keeps the model closer to the cloud (about 1.6 times the time);
    decoded leaves repeated at least 4 times in their split group within
    ``duplicate_tolerance`` (local units) keep one copy before the fit (0 keeps all);
    ``fill=False`` adds no cuboids for the groups of cloud points the model leaves
    unexplained (parts the decoder left out, such as an abutment).
    """
    if model is None and (DEFAULT_MODEL / "manifest.json").is_file():
        model = DEFAULT_MODEL
    return _rs.reconstruct(str(Path(workspace)), str(Path(out)),
                           None if model is None else str(Path(model)), views,
                           None if points is None else str(Path(points)), obb, num_points, seed,
                           mask_points, fit, fit_evaluations, tighten, search, ground, refine_box,
                           irregular_faces, compare_boxes, snap_angle, refine_length, second_fit,
                           duplicate_tolerance, fill, snap_reflect_angle)


__all__ = ["BridgeReconError", "__version__", "convert_colmap", "reconstruct"]
