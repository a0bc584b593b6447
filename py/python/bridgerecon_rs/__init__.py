"""bridgerecon_rs: the Rust kernels of bridgerecon (thin numpy bindings).

Every geometric kernel used in training and inference lives here, so a view
rasterised for training is byte-for-byte the view rasterised at inference.
"""

from ._native import *
from ._native import __version__  # noqa: F401
