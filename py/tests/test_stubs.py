"""The shipped .pyi stubs name every function and exception the extension exports."""

import ast
from pathlib import Path

import bridgerecon_rs._native as native

STUB = Path(__file__).resolve().parents[1] / "python" / "bridgerecon_rs" / "__init__.pyi"


def test_stubs_cover_the_extension():
    tree = ast.parse(STUB.read_text())
    declared = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    exported = {k for k in dir(native) if not k.startswith("_") and callable(getattr(native, k))}
    assert exported - declared == set(), f"missing from {STUB.name}: {sorted(exported - declared)}"
    assert declared - exported == set(), f"stubbed but not exported: {sorted(declared - exported)}"
