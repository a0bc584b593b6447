"""Training configs: plain TOML files (``py/configs/*.toml``) read into dataclasses.

Every field has a default, so a config names only what it changes; unknown keys are
an error naming the section and key (a typo must not silently train the wrong net).
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass
class ModelConfig:
    """Network sizes. Images are ``view_size``² pixels, two channels (grey, mask)."""

    view_size: int = 64
    num_views: int = 6
    num_points: int = 1024
    code_dim: int = 128
    # multi-view CNN: one Conv-PReLU-MaxPool block per entry (paper Table 3: 8..1024)
    mv_channels: list[int] = field(default_factory=lambda: [8, 16, 32, 64])
    mv_fc: list[int] = field(default_factory=lambda: [256])
    # point network: shared FC widths 3 -> ... (paper: 64, 256, 1024, 4096)
    point_widths: list[int] = field(default_factory=lambda: [64, 128, 256])
    fusion_hidden: int = 256
    # probes (roi::probe_points): points per slab across the bridge at the 4
    # PROBE_POSITIONS, through a shared point network of ``probe_widths``, the 4
    # features concatenated into the fusion; 0: no probes (the encoder's third input)
    probe_points: int = 0
    probe_widths: list[int] = field(default_factory=lambda: [64, 128, 128])
    # 1 (with probes): the encoder also takes roi's deck strip (the deck band at 512
    # cells along the half length, elevation and plan), through models.StripNet into
    # the attribute head beside the other close-ups
    deck_strip: int = 0
    # 1 (with the deck strip): StripNet also reads the strip's spectrum along the half
    # length (per plane, the magnitudes of its column sums' DFT at 1-255 cycles, each
    # plane's scaled to mean 1) through an FC-PReLU of 64: the panel count is a
    # frequency (bench/attribute_probe.py --strip-spectrum)
    strip_spectrum: int = 0
    # 1: the encoder's attribute head predicts the generator's structural parameters
    # (data.ATTRIBUTES; trained with weight loss.attributes) and the fusion sees them
    attribute_head: int = 0
    # 1 (with the attribute head): the head also regresses the log of the bridge's copy
    # counts (data.COUNTS: panels per half deck, a cable family's), trained with weight
    # loss.attributes · loss.attribute_counts, and the fusion sees each as log n / 5
    # and n / 100 beside the attributes' softmaxes
    attribute_counts: int = 0
    dropout: float = 0.5
    node_cls_hidden: int = 20
    # 1: the node classifier also sees the tree's root code beside the node's own
    # (the ONNX node_cls takes "root"): with the shipped networks' teacher-forced codes
    # frozen, a fresh classifier reached test node accuracy 0.961 on the node codes
    # alone and 0.976 with the root code too (bench/node_probe.py: what the deep nodes
    # miss is still in the root)
    node_cls_root: int = 0
    # 1: the node classifier's input goes through a batch norm first (a fixed
    # standardisation at inference): bench/node_probe.py's one-layer classifier of 256
    # on the root and node codes reached 0.972 standardised, 0.9645 on the raw codes
    node_cls_norm: int = 0
    split_hidden: int = 181
    similar_hidden: int = 136
    shape_cls_hidden: int = 20
    shape_hidden: int = 64
    occupancy_resolution: int = 16
    occupancy_channels: int = 16
    # box networks (bird view -> 5, front view -> 2): Conv-BN-PReLU-Conv-BN-PReLU-MP blocks
    bird_size: int = 64
    bird_channels: int = 2
    box_channels: list[int] = field(default_factory=lambda: [8, 16, 32, 64])
    box_fc: list[int] = field(default_factory=lambda: [256])
    # 1: the box nets' first convolution also sees the pixel coordinates (CoordConv)
    box_coords: int = 1
    # 1: in eval mode (and in ONNX) the box nets average over the view's symmetries
    box_tta: int = 1


@dataclass
class LossConfig:
    """The paper's weights (λcls, λshape, λsim) = (1, 20, 5)."""

    cls: float = 1.0
    shape: float = 20.0
    sim: float = 5.0
    occupancy: float = 1.0  # weight of the occupancy BCE inside an irregular's shape loss
    # w of a translation's copy count inside Lsim's (w·(pred − gt))²: counts reach ~140,
    # so at w = 1 their squared errors outweigh every other term (docs in losses.py)
    count: float = 1.0
    # > 0: a translation's copy count is scored by its relative error instead,
    # (w·(pred − gt)/gt)² with this w (a count of 27 off by 3 costs what one of 9 off by 1
    # does, as the component count measures it); 0 keeps the absolute ``count`` weight
    count_relative: float = 0.0
    # w of a reflection's offset and normal, and of a translate-1D direction (1: the
    # paper's plain squared error, which left them 4.7 % of runs/cpu6's test-split Lsim
    # beside the counts' 65 %)
    reflect: float = 1.0
    direction: float = 1.0
    # > 0: also the copies' extent (count − 1)·step of a translation, relative to the
    # truth's, with this w (what the cloud shows where the copies cannot be counted);
    # at 4 and 10 on top of cpu-probes-ft: closer network-only, farther through
    # reconstruct (docs/paper-table.md)
    extent: float = 0.0
    # weight of the attribute head's mean cross-entropy (model.attribute_head = 1)
    attributes: float = 0.0
    # weight (times ``attributes``) of the squared error of the head's log copy counts
    # (model.attribute_counts = 1), summed over data.COUNTS
    attribute_counts: float = 1.0


@dataclass
class DataConfig:
    """Synthetic samples from ``bridgerecon_rs.synth_training_sample``; split seeds are
    disjoint ranges (train: seed + i, val: seed + 10^6 + i, test: seed + 2·10^6 + i)."""

    preset: str = "train"
    seed: int = 0
    train_count: int = 2000
    val_count: int = 100
    test_count: int = 100
    dense_samples: int = 60000


@dataclass
class TrainConfig:
    """Adam (β = 0.9, 0.999) with exponential decay from ``lr`` to ``lr_final`` over
    ``epochs`` (paper §3.1: 1e-3 → 1e-6)."""

    epochs: int = 500
    batch_size: int = 1
    lr: float = 1e-3
    lr_final: float = 1e-6
    seed: int = 0
    threads: int = 2
    checkpoint_every: int = 1
    #: The attribute path's rate (the attribute head and the close-ups' networks
    #: behind it, trained by the attribute loss alone), decaying by the same factor;
    #: 0: ``lr`` like the rest.
    attribute_lr: float = 0.0
    #: Only these networks (models.NETWORK_NAMES) are trained, the rest kept as they
    #: are (in eval mode: batch norm statistics and dropout as at inference); empty:
    #: all tree networks.
    only: list[str] = field(default_factory=list)
    #: These networks start fresh (their own initialisation) in a run from ``--init``,
    #: not from the start's tensors (nor widened from them).
    fresh: list[str] = field(default_factory=list)


@dataclass
class BoxConfig:
    """Box networks (paper §2.2.1, §3.1: Adam, 1e-2 → 1e-6, batch 3, 200 epochs).

    Samples are synthetic COLMAP workspaces (``rs.synth_write_sample``) whose dense cloud
    goes through ``rs.sphere_filter(k=sphere_k)`` → ``rs.bird_view`` (density + height)
    and ``rs.front_view`` inside the footprint. ``sphere_k`` = 2, not the paper's 1: a
    k = 1 sphere (radius = RMS distance ≈ 0.29 · length for a long deck) cuts the ends of
    the bridge off the bird view; the cpu config uses 1.5 (the ends of every training
    bridge lie within 1.3 σ, and a smaller sphere puts more pixels across the deck). The
    networks train on ``boxes.bird_fit_loss`` / ``front_fit_loss`` (yaw term weighted by
    ``angle_weight``), with the views' symmetries as augmentation when ``augment`` = 1;
    the paper's relative error, with denominators clamped to at least
    ``min_denominator`` (a yaw near 0 would otherwise weigh without bound), is logged."""

    train_count: int = 600
    val_count: int = 32
    test_count: int = 50
    dense_samples: int = 60000
    sphere_k: float = 2.0
    epochs: int = 200
    batch_size: int = 3
    lr: float = 1e-2
    lr_final: float = 1e-6
    min_denominator: float = 0.05
    # weight of the yaw term of the training loss (boxes.bird_fit_loss), already scaled
    # by the box's aspect dx / (2 dy)
    angle_weight: float = 1.0
    # 1: random symmetries of the views in training (8 of the square bird view with the
    # matching targets, a left-right mirror of the front view)
    augment: int = 1


@dataclass
class Config:
    name: str = "cpu"
    model: ModelConfig = field(default_factory=ModelConfig)
    loss: LossConfig = field(default_factory=LossConfig)
    data: DataConfig = field(default_factory=DataConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    box: BoxConfig = field(default_factory=BoxConfig)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


_SECTIONS = {
    "model": ModelConfig,
    "loss": LossConfig,
    "data": DataConfig,
    "train": TrainConfig,
    "box": BoxConfig,
}


def config_from_dict(d: dict[str, Any], source: str = "<dict>") -> Config:
    """Builds a :class:`Config`; raises ValueError naming ``source``, section and key."""
    cfg = Config()
    for key, value in d.items():
        if key == "name":
            cfg.name = str(value)
            continue
        if key not in _SECTIONS:
            raise ValueError(
                f"{source}: unknown section [{key}] (known: name, {', '.join(_SECTIONS)})"
            )
        if not isinstance(value, dict):
            raise TypeError(f"{source}: [{key}] must be a table")
        cls = _SECTIONS[key]
        known = {f.name: f for f in dataclasses.fields(cls)}
        section = getattr(cfg, key)
        for k, v in value.items():
            if k not in known:
                raise ValueError(f"{source}: unknown key {key}.{k}")
            default = getattr(section, k)
            if isinstance(default, bool) or not isinstance(default, (int, float, list, str)):
                raise TypeError(f"{source}: {key}.{k} has an unsupported type")
            if isinstance(default, list):
                if not isinstance(v, list):
                    raise TypeError(f"{source}: {key}.{k} must be a list")
                v = [type(default[0])(x) for x in v] if default else list(v)
            elif isinstance(default, float):
                v = float(v)
            elif isinstance(default, int):
                if isinstance(v, (float, bool)):
                    raise TypeError(f"{source}: {key}.{k} must be an integer, got {v!r}")
                v = int(v)
            setattr(section, k, v)
    m = cfg.model
    if m.occupancy_resolution % 4 != 0:
        raise ValueError(f"{source}: model.occupancy_resolution must be a multiple of 4")
    if m.view_size % (2 ** len(m.mv_channels)) != 0:
        raise ValueError(f"{source}: model.view_size must be divisible by 2^len(mv_channels)")
    if m.bird_size % (2 ** len(m.box_channels)) != 0:
        raise ValueError(f"{source}: model.bird_size must be divisible by 2^len(box_channels)")
    return cfg


def load_config(path: str | Path) -> Config:
    """Reads a TOML config file."""
    p = Path(path)
    with p.open("rb") as f:
        d = tomllib.load(f)
    return config_from_dict(d, str(p))
