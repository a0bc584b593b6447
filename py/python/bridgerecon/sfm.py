"""Photographs → COLMAP workspace with pycolmap's structure from motion (CPU).

    python -m bridgerecon.sfm PHOTOS_DIR WORKSPACE [--camera-model SIMPLE_RADIAL]
        [--max-image-size 1600] [--seed 0]

writes ``WORKSPACE/images/`` (copies of the photographs), ``WORKSPACE/sparse/0/``
(binary COLMAP model of the largest reconstruction) and ``WORKSPACE/database.db``.
Dense MVS (``patch_match_stereo``) needs CUDA and is not available in the CPU
wheel, so the workspace has no ``dense/fused.ply``: ``bridgerecon-cli reconstruct``
then uses the sparse points (with a warning), or a dense cloud from another MVS
tool given with ``--points FILE``.

The model is written to a temporary folder and renamed when complete; an
interrupted run leaves no ``sparse/0``.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

import bridgerecon_rs as _rs

IMAGE_EXTS = {".jpg", ".jpeg", ".png", ".tif", ".tiff", ".bmp"}


def photos_to_workspace(
    photos: str | Path,
    workspace: str | Path,
    *,
    camera_model: str = "SIMPLE_RADIAL",
    single_camera: bool = True,
    max_image_size: int = 1600,
    seed: int = 0,
    num_threads: int = -1,
) -> dict:
    """Runs feature extraction, exhaustive matching and incremental mapping on the
    photographs in ``photos`` and writes a COLMAP workspace at ``workspace``.

    Returns ``bridgerecon_rs.open_workspace(workspace)``'s report. Raises
    ``bridgerecon_rs.InvalidInputError`` when there are fewer than 2 photographs or
    nothing could be reconstructed.
    """
    import pycolmap

    photos, workspace = Path(photos), Path(workspace)
    names = sorted(p.name for p in photos.iterdir() if p.suffix.lower() in IMAGE_EXTS) if photos.is_dir() else []
    if len(names) < 2:
        raise _rs.InvalidInputError(
            f"{photos}: found {len(names)} photographs ({', '.join(sorted(IMAGE_EXTS))}); at least 2 are needed")
    pycolmap.set_random_seed(seed)
    images = workspace / "images"
    images.mkdir(parents=True, exist_ok=True)
    for n in names:
        if not (images / n).exists():
            shutil.copy2(photos / n, images / n)
    db = workspace / "database.db"
    if db.exists():
        db.unlink()
    reader = pycolmap.ImageReaderOptions()
    reader.camera_model = camera_model
    extraction = pycolmap.FeatureExtractionOptions()
    extraction.max_image_size = max_image_size
    extraction.num_threads = num_threads
    pycolmap.extract_features(
        db, images, image_names=names,
        camera_mode=pycolmap.CameraMode.SINGLE if single_camera else pycolmap.CameraMode.PER_IMAGE,
        reader_options=reader, extraction_options=extraction, device=pycolmap.Device.cpu)
    pycolmap.match_exhaustive(db, device=pycolmap.Device.cpu)
    opts = pycolmap.IncrementalPipelineOptions()
    opts.random_seed = seed
    opts.num_threads = num_threads
    with tempfile.TemporaryDirectory(dir=workspace) as tmp:
        models = pycolmap.incremental_mapping(db, images, tmp, options=opts)
        if not models:
            raise _rs.InvalidInputError(
                f"{photos}: structure from motion registered no images (too few matches: "
                "more overlap or texture is needed)")
        best = max(models.values(), key=lambda r: r.num_reg_images())
        staged = Path(tmp) / "best"
        staged.mkdir()
        best.write_binary(str(staged))
        final = workspace / "sparse" / "0"
        final.parent.mkdir(parents=True, exist_ok=True)
        if final.exists():
            shutil.rmtree(final)
        staged.rename(final)
    return _rs.open_workspace(workspace)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bridgerecon.sfm", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("photos")
    ap.add_argument("workspace")
    ap.add_argument("--camera-model", default="SIMPLE_RADIAL")
    ap.add_argument("--max-image-size", type=int, default=1600)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    try:
        ws = photos_to_workspace(a.photos, a.workspace, camera_model=a.camera_model,
                                 max_image_size=a.max_image_size, seed=a.seed)
    except _rs.BridgeReconError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    for f in ws["found"]:
        print("found:  ", f)
    for m in ws["missing"]:
        print("missing:", m)
    return 0


if __name__ == "__main__":
    sys.exit(main())
