"""How many decoded cable-stayed fans are read right from the points above the deck.

Each bridge of the split is decoded and its rows set as the evaluation and
``reconstruct`` set them (``bridgerecon.evaluate.set_rows``); every fan that
``tree_set_cable_fans`` read is matched by tree path to the true tree's and counts as
right when its copy count is the true one. The true tree's fans are read the same way
(``truth-read``: what the reading gives from the true towers and reach). Prints the
fans read wrong (decoded and set count, truth, first anchor and step as set and true,
the tower face and where it came from, the range), and how many were right.

    .venv/bin/python bench/cable_fans.py runs/cpu17/last.pt --cache runs/cpu11/data \
        [--split val] [--count 100] [--json out.json]
"""

import collections
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py" / "python"))

from bridgerecon.evaluate import decoded, set_rows
from split_args import load_split, split_parser


def main() -> int:
    ap = split_parser(__doc__)
    a = ap.parse_args()
    _, heads, samples = load_split(a)
    fans = []
    for c, d in decoded(heads, samples):
        if d["root"] is None or "cables" not in c:
            continue
        _, rec = set_rows(json.dumps(d["root"]), c)
        _, trec = set_rows(c["tree_json"], c)
        theirs = {f["path"]: f for f in trec.get("cable_fans", [])}
        for f in rec.get("cable_fans", []):
            fans.append({"seed": c["seed"], "path": f["path"], "read": f, "truth": theirs.get(f["path"])})
    matched = [f for f in fans if f["truth"] is not None]
    right = [f for f in matched if f["read"]["count"][1] == f["truth"]["count"][0]]
    truth_right = sum(f["truth"]["count"][1] == f["truth"]["count"][0] for f in matched)
    for f in matched:
        r, t = f["read"], f["truth"]
        if f in right:
            continue
        print(
            f"{f['seed']} {f['path']}: count {r['count'][0]} -> {r['count'][1]}, truth {t['count'][0]}"
            f" (truth-read {t['count'][1]}); first {r['first_m'][1]:.1f} m (true {t['first_m'][0]:.1f}),"
            f" step {r['step_m'][1]:.2f} m (true {t['step_m'][0]:.2f})"
            + (
                f"; face {r['face_m'][1]:.1f} m from {r['face_from']} (truth-read {t['face_m'][1]:.1f});"
                f" range {min(r['range_m']):.0f}-{max(r['range_m']):.0f} m to {r['range_from']}"
                if "face_m" in r
                else ""
            )
        )
    faces = collections.Counter(f["read"].get("face_from") for f in fans)
    ranges = collections.Counter(f["read"].get("range_from") for f in fans)
    print(f"{a.split}: {len(fans)} fans read, {len(matched)} with a true fan at the same path")
    print(f"  right (the true count): {len(right)} of {len(matched)}; the true trees' fans read: {truth_right}")
    print(f"  tower faces from: {dict(faces)}; ranges to: {dict(ranges)}")
    if a.json:
        out = {"split": a.split, "read": len(fans), "matched": len(matched), "right": len(right), "fans": fans}
        Path(a.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
