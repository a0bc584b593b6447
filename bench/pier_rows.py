"""How many bridges come out with their row of auxiliary piers right.

Each bridge of the split is decoded and its rows set as the evaluation and
``reconstruct`` set them (``bridgerecon.evaluate.set_rows``), once without the pier
step (``decoded``: the decoder's row as it is) and once with it (``read``:
``tree_set_pier_rows``, which sets the decoded row, puts one in where the tree has
none or takes the decoded one out). A bridge's row is right when the tree's first row
of blocks reaching below the top of the deck's band (``tree_pier_rows``) has the true
row's count (none for none) and every pier within 2.5 m of the true one. Prints, for both, how many are
right, how many have a row too many, too few, the wrong count or the piers misplaced,
what the step did (rows set, put in, taken out), and the bridges still wrong.

    .venv/bin/python bench/pier_rows.py runs/cpu17/last.pt --cache runs/cpu11/data \
        [--split val] [--count 100] [--json out.json]
"""

import collections
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py" / "python"))

import bridgerecon_rs as rs
from bridgerecon.evaluate import decoded, set_rows
from split_args import load_split, split_parser

#: A pier within this many metres of the true one is in its place.
PLACE_M = 2.5


def piers_m(doc, band_hi: float, dz: float) -> list[float]:
    """The places (metres from the middle, folded) of the first row of blocks reaching
    below the top of the deck's band, or none."""
    rows = [r for r in rs.tree_pier_rows(doc) if r["lowest_z"] < band_hi]
    if not rows:
        return []
    r = rows[0]
    x0 = abs(r["centre_x"])
    return [(x0 + k * r["distance"]) * dz for k in range(r["count"])]


def verdict(got: list[float], true: list[float]) -> str:
    if len(got) == len(true):
        if all(abs(a - b) <= PLACE_M for a, b in zip(got, true)):
            return "right"
        return "misplaced"
    if not got:
        return "none"
    if not true:
        return "extra row"
    return "wrong count"


def main() -> int:
    ap = split_parser(__doc__)
    a = ap.parse_args()
    _, heads, samples = load_split(a)
    per = []
    for c, d in decoded(heads, samples):
        if d["root"] is None or "piers" not in c:
            continue
        band_hi, dz = float(c["piers_band"][1]), float(c["obb"][6])
        true = piers_m(c["tree_json"], band_hi, dz)
        before, _ = set_rows(json.dumps(d["root"]), c, pier_rows=False)
        after, rec = set_rows(json.dumps(d["root"]), c)
        got = {"decoded": piers_m(before, band_hi, dz), "read": piers_m(after, band_hi, dz)}
        per.append(
            {
                "seed": c["seed"],
                "true_m": true,
                **{f"{k}_m": v for k, v in got.items()},
                **{k: verdict(v, true) for k, v in got.items()},
                "edits": [p["edit"] for p in rec.get("pier_rows") or []],
            }
        )
    n = len(per)
    kinds = ["right", "extra row", "none", "wrong count", "misplaced"]
    print(f"{n} {a.split} bridges, {sum(bool(r['true_m']) for r in per)} with piers\n")
    print("| rows | " + " | ".join(kinds) + " |\n|---|" + "---:|" * len(kinds))
    for which in ("decoded", "read"):
        tally = collections.Counter(r[which] for r in per)
        print(f"| {which} | " + " | ".join(str(tally[k]) for k in kinds) + " |")
    edits = collections.Counter(e for r in per for e in r["edits"])
    print(f"\nrows set {edits['set']}, put in {edits['added']}, taken out {edits['removed']}")
    print("\nstill wrong (seed, verdict, true, read, edits):")
    for r in per:
        if r["read"] != "right":
            print(
                f"  {r['seed']} {r['read']} true {[round(x) for x in r['true_m']]} "
                f"read {[round(x) for x in r['read_m']]} {r['edits']}"
            )
    if a.json:
        Path(a.json).write_text(json.dumps(per, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
