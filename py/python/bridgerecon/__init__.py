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


__all__ = ["BridgeReconError", "__version__", "convert_colmap"]
