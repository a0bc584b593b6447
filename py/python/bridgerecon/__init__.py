"""bridgerecon: the Python face of the project (training, evaluation, entry points).

Geometry comes from :mod:`bridgerecon_rs`; nothing here re-implements a kernel.
"""

import bridgerecon_rs as _rs

__version__ = _rs.__version__
BridgeReconError = _rs.BridgeReconError

__all__ = ["BridgeReconError", "__version__"]
