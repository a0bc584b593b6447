"""The arguments the split benches share: a checkpoint, the splits' cache, the split,
its count and a JSON file; and the split's samples with the checkpoint's networks."""

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py" / "python"))

from bridgerecon.evaluate import checkpoint_heads, split_samples


def split_parser(doc: str | None) -> argparse.ArgumentParser:
    """A parser with ``checkpoint``, ``--cache``, ``--split``, ``--count`` and ``--json``."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint")
    ap.add_argument("--cache", required=True, help="the splits' cache folder")
    ap.add_argument("--split", choices=["test", "val"], default="test")
    ap.add_argument("--count", type=int, default=100, help="test bridges")
    ap.add_argument("--json", default=None)
    return ap


def load_split(a: argparse.Namespace):
    """``(config, networks, samples)`` of the parsed arguments' checkpoint and split."""
    cfg, heads = checkpoint_heads(a.checkpoint)
    return cfg, heads, split_samples(cfg, a.split, a.count, a.cache)
