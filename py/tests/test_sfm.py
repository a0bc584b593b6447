"""Photographs → workspace with pycolmap SfM, on renders of a synthetic bridge."""

import subprocess
from pathlib import Path

import bridgerecon_rs as br
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
CLI = ROOT / "target" / "release" / "bridgerecon-cli"


def _centers(model):
    out = {}
    for im in model["images"]:
        w, x, y, z = im["qvec"]
        q = np.array([w, x, y, z]) / np.linalg.norm([w, x, y, z])
        w, x, y, z = q
        r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        out[im["name"]] = -r.T @ np.asarray(im["tvec"])
    return out


def _umeyama(src, dst):
    mu_s, mu_d = src.mean(0), dst.mean(0)
    a, b = src - mu_s, dst - mu_d
    u, s, vt = np.linalg.svd(b.T @ a / len(src))
    d = np.eye(3)
    d[2, 2] = np.sign(np.linalg.det(u @ vt))
    r = u @ d @ vt
    scale = np.trace(np.diag(s) @ d) / a.var(0).sum()
    return scale, r, mu_d - scale * r @ mu_s


def test_too_few_photographs_is_a_clear_error(tmp_path):
    from bridgerecon.sfm import photos_to_workspace
    (tmp_path / "p").mkdir()
    with pytest.raises(br.InvalidInputError, match="at least 2 are needed"):
        photos_to_workspace(tmp_path / "p", tmp_path / "ws")


@pytest.mark.slow
def test_sfm_on_synthetic_renders_recovers_the_camera_path(tmp_path):
    from bridgerecon.sfm import photos_to_workspace
    syn = tmp_path / "syn"
    subprocess.run([str(CLI), "synth", "--out", str(syn), "--count", "1", "--seed", "3",
                    "--preset", "demo", "--views", "40", "--image-size", "800", "600"], check=True)
    sample = syn / "sample_000000"
    ws = photos_to_workspace(sample / "images", tmp_path / "ws", seed=0)
    got = _centers(ws["model"])
    truth = _centers(br.read_colmap(sample / "sparse" / "0"))
    names = sorted(set(got) & set(truth))
    assert len(names) >= 20, f"only {len(names)} of 40 photographs registered"
    src = np.array([got[n] for n in names])
    dst = np.array([truth[n] for n in names])
    s, r, t = _umeyama(src, dst)
    resid = np.linalg.norm((s * (r @ src.T)).T + t - dst, axis=1)
    spread = np.linalg.norm(dst - dst.mean(0), axis=1).mean()
    # camera centres agree with the simulated flight after a similarity transform
    assert np.median(resid) < 0.01 * spread, (np.median(resid), spread)
    assert len(ws["model"]["points3D"]["ids"]) > 500
