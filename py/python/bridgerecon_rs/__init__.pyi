"""Type stubs for bridgerecon_rs (geom part; other crates' functions are listed in their own sections)."""

from os import PathLike
from typing import Any, Sequence

import numpy as np
import numpy.typing as npt

__version__: str

class BridgeReconError(Exception): ...
class FormatError(BridgeReconError): ...
class InvalidInputError(BridgeReconError): ...
class FileError(BridgeReconError): ...

_Points = npt.NDArray[np.float64] | npt.NDArray[np.float32]
_Path = str | PathLike[str]

def chamfer(
    a: _Points, b: _Points, *, thresholds: Sequence[float] = ..., precision: str = "f32"
) -> dict[str, Any]:
    """Symmetric Chamfer (Euclidean), directional means, squared variant, Hausdorff,
    F-score per threshold. a: (N, 3), b: (M, 3), metres. Releases the GIL."""

def read_points(path: _Path) -> dict[str, Any]:
    """PLY / LAS / LAZ (or OBJ / glTF vertices) → positions (N,3) f64, colors (N,3) u8 | None,
    normals (N,3) f32 | None."""

def read_mesh(path: _Path) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.uint32]]:
    """PLY / OBJ / glTF / GLB → vertices (V,3) f64 (z-up world), faces (F,3) u32."""

def write_ply(
    path: _Path, positions: _Points, faces: npt.NDArray[np.int64] | None = None, *,
    ascii: bool = False, double: bool = False,
) -> None: ...

def sample_surface(
    vertices: _Points, faces: npt.NDArray[np.int64], n: int, seed: int
) -> npt.NDArray[np.float64]:
    """(n, 3) area-weighted surface samples; same seed, same points."""

def project(
    model: str, width: int, height: int, params: Sequence[float], points_cam: _Points
) -> npt.NDArray[np.float64]:
    """Camera-frame points (N,3) → distorted pixels (N,2), COLMAP's models; z <= 0 → NaN."""

def unproject(
    model: str, width: int, height: int, params: Sequence[float], pixels: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """Pixels (N,2) → undistorted normalised coordinates (N,2)."""

def read_colmap(path: _Path) -> dict[str, Any]: ...
def open_workspace(path: _Path) -> dict[str, Any]: ...
def convert_colmap(src: _Path, dst: _Path, fmt: str) -> None: ...

def __getattr__(name: str) -> Any: ...  # functions of the tree, roi, synth and export bindings
