"""Shared tiny config for the test_nn_* files (seconds on a CPU)."""

import pytest

torch = pytest.importorskip("torch")

from bridgerecon.config import config_from_dict

torch.set_num_threads(1)


def tiny_config():
    return config_from_dict(
        {
            "name": "tiny",
            "model": {
                "view_size": 16,
                "num_views": 2,
                "num_points": 64,
                "mv_channels": [4, 8],
                "mv_fc": [32],
                "point_widths": [16, 32],
                "fusion_hidden": 32,
                "dropout": 0.0,
                "shape_hidden": 16,
                "occupancy_resolution": 8,
                "occupancy_channels": 4,
                "bird_size": 16,
                "box_channels": [4, 8],
                "box_fc": [16],
                "split_hidden": 32,
                "similar_hidden": 32,
            },
            "data": {"train_count": 4, "val_count": 2, "test_count": 2, "dense_samples": 4000},
            "train": {"epochs": 2, "batch_size": 2, "lr": 3e-3, "lr_final": 1e-3, "threads": 1},
        },
        "tiny",
    )
