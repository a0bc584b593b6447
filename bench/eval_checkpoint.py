"""Test-split metrics of a tree-training checkpoint (torch, free decoding + teacher forcing).

    .venv/bin/python bench/eval_checkpoint.py runs/cpu/best.pt --count 100 \
        --cache runs/cpu/data --json runs/cpu/test_metrics.json

The same numbers `bridgerecon train --bundle` records; for checking a run while it trains.
"""

import argparse
import json
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py" / "python"))

from bridgerecon.config import config_from_dict
from bridgerecon.evaluate import COUNT_MODES, SURFACE_POINTS, evaluate_torch
from bridgerecon.models import BridgeNet


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint")
    ap.add_argument("--count", type=int, default=None, help="test bridges (default: the config's)")
    ap.add_argument(
        "--split",
        choices=("test", "val"),
        default="test",
        help="the split evaluated (val: the validation split, its config's count)",
    )
    ap.add_argument("--cache", default=None, help="the run's data folder (test.pt cache)")
    ap.add_argument("--json", default=None)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument(
        "--count-mode",
        default="none",
        choices=COUNT_MODES,
        help="what decoding does with the encoder's copy counts (evaluate.COUNT_MODES)",
    )
    ap.add_argument(
        "--no-deck-panels",
        action="store_true",
        help="keep the decoded panel row (no panel count and length from the deck strip)",
    )
    ap.add_argument(
        "--no-cable-fans",
        action="store_true",
        help="keep the decoded cable fans (no anchors from the points above the deck)",
    )
    ap.add_argument(
        "--no-pier-rows",
        action="store_true",
        help="keep the decoded row of piers and abutment (nothing from the points under "
        "the deck)",
    )
    ap.add_argument(
        "--no-box-girder",
        action="store_true",
        help="leave a box girder's segment to the fit (no section from the deck's band "
        "and strip)",
    )
    ap.add_argument(
        "--fit-points",
        type=int,
        default=0,
        help="also fit each decoded tree to this many points of its sample's cloud, as "
        "reconstruct does (recon's 24000; 0: no fit), and report the fitted trees' figures",
    )
    ap.add_argument(
        "--fit-evaluations", type=int, default=10000, help="the fit's cost evaluations at most"
    )
    ap.add_argument(
        "--surface-points",
        type=int,
        default=SURFACE_POINTS,
        help="surface samples per model for the Chamfer (default %(default)s, as the CLI's "
        "eval; the floor, two samplings of the truth, is reported beside it)",
    )
    ap.add_argument(
        "--per-bridge", default=None, help="also write every bridge's figures to this JSON file"
    )
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    ck = torch.load(a.checkpoint, weights_only=False)
    cfg = config_from_dict(ck["config"], a.checkpoint)
    model = BridgeNet(cfg.model)
    model.load_state_dict(ck["model"])
    m = evaluate_torch(
        model.eval(),
        cfg,
        count=a.count,
        cache_dir=a.cache,
        count_mode=a.count_mode,
        deck_panels=not a.no_deck_panels,
        cable_fans=not a.no_cable_fans,
        pier_rows=not a.no_pier_rows,
        box_girder=not a.no_box_girder,
        split=a.split,
        fit_points=a.fit_points,
        fit_evaluations=a.fit_evaluations,
        surface_points=a.surface_points,
    )
    m["count_mode"] = a.count_mode
    m["deck_panels"] = not a.no_deck_panels
    m["cable_fans"] = not a.no_cable_fans
    m["pier_rows"] = not a.no_pier_rows
    m["box_girder"] = not a.no_box_girder
    m["split"] = a.split
    per = m.pop("per_bridge", None)
    if a.per_bridge:
        Path(a.per_bridge).write_text(json.dumps(per, indent=1))
    m["checkpoint_epoch"] = ck.get("epoch")
    text = json.dumps(m, indent=1)
    print(text)
    if a.json:
        Path(a.json).write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
