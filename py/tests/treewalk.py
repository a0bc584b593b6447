"""Helpers shared by the deck-panel, cable-fan and pier tests: a small synthetic
sample's options and walks over a tree document's translations and leaves."""

#: A small training sample with the deck strip (the cables added where asked for).
SAMPLE = {
    "size": 16,
    "views": (2, 2),
    "points": (16, 16),
    "dense_samples": 300000,
    "tower_resolution": 8,
    "probe_points": 16,
    "deck_strip": True,
}


def translations(node, kind, path="", out=None):
    """Every similar node of type ``kind`` ("translate1d", "translate2d") in a tree
    document's ``root``, pre-order: ``(path, node)`` pairs."""
    out = [] if out is None else out
    if node[0] == "split":
        translations(node[1], kind, path + "/0", out)
        translations(node[2], kind, path + "/1", out)
    elif node[0] == "similar":
        if node[2]["type"] == kind:
            out.append((path or "/", node))
        translations(node[1], kind, path + "/s", out)
    return out


def leaf_paths(node, path=""):
    """(path, shape node) of every leaf of a tree document's ``root``, in the tree-path
    syntax, pre-order."""
    if node[0] == "split":
        yield from leaf_paths(node[1], path + "/0")
        yield from leaf_paths(node[2], path + "/1")
    elif node[0] == "similar":
        yield from leaf_paths(node[1], path + "/s")
    else:
        yield path, node
