"""The torch networks (paper §2.2.1 and §2.3), sized by a :class:`~bridgerecon.config.ModelConfig`.

Shapes (all float32):

* :class:`BirdBoxNet`, :class:`FrontBoxNet` (on :class:`BoxCNN`) — ``bird`` / ``front``
  (B, C, S, S) → (B, 5) or (B, 2).
* :class:`Encoder` — ``views`` (B, V, 2, S, S) grey/255 and mask in [0, 1], ``points``
  (B, P, 3) bridge-local normalised frame → ``code`` (B, 128). V and P are free.
* Heads on codes (N, 128): :class:`NodeClassifier` → logits (N, 3) (split, similar,
  shape); :class:`SplitHead` → left, right (N, 128); :class:`SimilarHead` → child (N, 128),
  params (N, 16); :class:`ShapeClassifier` → logits (N, 3) (cuboid, cylinder,
  irregular); :class:`CuboidHead` (N, 8); :class:`CylinderHead` (N, 7);
  :class:`IrregularHead` → box (N, 6), occupancy (N, R, R, R) probabilities, [z][y][x].
"""

from __future__ import annotations

import itertools
import math

import torch
from torch import nn
from torch.nn import functional as F

from .config import ModelConfig

#: Fixed output scale of the similar head: entry 3 is a copy count (up to ~100) or a
#: reflection offset; scaling it lets a unit-sized pre-activation reach real counts.
SIMILAR_SCALE = [1.0, 1.0, 1.0, 10.0] + [1.0] * 12


def mlp(widths: list[int], dropout: float = 0.0, last_act: bool = False) -> nn.Sequential:
    """FC–PReLU stack over ``widths`` (in, hidden..., out); dropout after hidden FCs."""
    layers: list[nn.Module] = []
    for i in range(len(widths) - 1):
        layers.append(nn.Linear(widths[i], widths[i + 1]))
        last = i == len(widths) - 2
        if not last or last_act:
            if dropout > 0 and not last:
                layers.append(nn.Dropout(dropout))
            layers.append(nn.PReLU())
    return nn.Sequential(*layers)


class BoxCNN(nn.Module):
    """VGG-style box network (paper Table 1): blocks Conv–BN–PReLU–Conv–BN–PReLU–MaxPool,
    then FC–PReLU–Dropout layers and a linear output of ``out_dim``. With ``coords`` the
    first convolution also sees two fixed channels, the pixel centres' x and y in (0, 1)
    (CoordConv): the outputs are absolute positions in the view."""

    def __init__(
        self,
        in_ch: int,
        size: int,
        channels: list[int],
        fc: list[int],
        out_dim: int,
        dropout: float,
        coords: bool = False,
    ):
        super().__init__()
        blocks: list[nn.Module] = []
        self.coords = coords
        if coords:
            c = (torch.arange(size, dtype=torch.float32) + 0.5) / size
            grid = torch.stack([c[None, :].expand(size, size), c[:, None].expand(size, size)])
            self.register_buffer("grid", grid[None], persistent=False)
        c = in_ch + (2 if coords else 0)
        for w in channels:
            blocks += [
                nn.Conv2d(c, w, 3, padding=1),
                nn.BatchNorm2d(w),
                nn.PReLU(),
                nn.Conv2d(w, w, 3, padding=1),
                nn.BatchNorm2d(w),
                nn.PReLU(),
                nn.MaxPool2d(2),
            ]
            c = w
        self.features = nn.Sequential(*blocks)
        flat = c * (size // 2 ** len(channels)) ** 2
        self.head = mlp([flat, *fc, out_dim], dropout)

    def raw(self, x: torch.Tensor) -> torch.Tensor:
        if self.coords:
            x = torch.cat([x, self.grid.expand(x.shape[0], -1, -1, -1)], 1)
        return self.head(self.features(x).flatten(1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.raw(x)


def _bird_inverse(r: torch.Tensor, flip_x: bool, flip_y: bool, transpose: bool) -> torch.Tensor:
    """Maps raw bird outputs ``(tx, ty, c, s, ..)`` made on a view transformed by
    (flip columns, then flip rows, then transpose) back to the untransformed view; the
    doubled angle (c, s) = (cos 2rz, sin 2rz) goes to (c, −s) under a flip and (−c, s)
    under the transpose (rz → π/2 − rz, ty down the view)."""
    tx, ty, c, s, rest = r[:, 0:1], r[:, 1:2], r[:, 2:3], r[:, 3:4], r[:, 4:]
    if transpose:
        tx, ty, c = ty, tx, -c
    if flip_y:
        ty, s = 1.0 - ty, -s
    if flip_x:
        tx, s = 1.0 - tx, -s
    return torch.cat([tx, ty, c, s, rest], 1)


def bird_transform(x: torch.Tensor, flip_x: bool, flip_y: bool, transpose: bool) -> torch.Tensor:
    """The view transform that :func:`_bird_inverse` undoes; x is (B, C, S, S)."""
    if flip_x:
        x = x.flip(-1)
    if flip_y:
        x = x.flip(-2)
    if transpose:
        x = x.transpose(-1, -2)
    return x


#: Extents are at most e ≈ 2.7 view widths: a bound that no box inside a view reaches,
#: so that a view unlike any in training cannot make exp overflow.
LOG_EXTENT_MAX = 1.0

#: The 8 symmetries of the square as (flip_x, flip_y, transpose).
DIHEDRAL = [(a, b, c) for c in (False, True) for b in (False, True) for a in (False, True)]


class BirdBoxNet(BoxCNN):
    """obb_bird: bird view (B, C, S, S) → ``obb_xy`` (B, 5) = (tx, ty, rz, dx, dy) as
    docs/model-bundle.md says. Internally :meth:`raw` is (B, 6) = (tx, ty, cos 2rz,
    sin 2rz, log dx, log dy): the doubled angle has no wrap-around at ±π/2 (a box and
    its half-turn are the same box) and log extents make the relative error additive.
    ``forward`` decodes rz = ½·atan2 ∈ (−π/2, π/2] and exp of the extents; in eval mode
    with ``tta`` it averages the raw outputs over the 8 symmetries of the square view
    (mapped back), one batched pass."""

    def __init__(self, in_ch, size, channels, fc, dropout, coords=True, tta=True):
        super().__init__(in_ch, size, channels, fc, 6, dropout, coords)
        self.tta = tta

    @staticmethod
    def decode(r: torch.Tensor) -> torch.Tensor:
        rz = 0.5 * torch.atan2(r[:, 3:4], r[:, 2:3])
        return torch.cat([r[:, 0:2], rz, torch.exp(r[:, 4:6].clamp(max=LOG_EXTENT_MAX))], 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.training or not self.tta:
            return self.decode(self.raw(x))
        b = x.shape[0]
        r = self.raw(torch.cat([bird_transform(x, *g) for g in DIHEDRAL], 0))
        back = [_bird_inverse(r[i * b : (i + 1) * b], *g) for i, g in enumerate(DIHEDRAL)]
        return self.decode(torch.stack(back, 0).mean(0))


class FrontBoxNet(BoxCNN):
    """obb_front: front view (B, C, S, S) → ``obb_z`` (B, 2) = (tz, dz); :meth:`raw` is
    (tz, log dz). In eval mode with ``tta`` it averages over the view and its mirror
    image left-right (the heights do not change)."""

    def __init__(self, in_ch, size, channels, fc, dropout, coords=True, tta=True):
        super().__init__(in_ch, size, channels, fc, 2, dropout, coords)
        self.tta = tta

    @staticmethod
    def decode(r: torch.Tensor) -> torch.Tensor:
        return torch.cat([r[:, 0:1], torch.exp(r[:, 1:2].clamp(max=LOG_EXTENT_MAX))], 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.training or not self.tta:
            return self.decode(self.raw(x))
        b = x.shape[0]
        r = self.raw(torch.cat([x, x.flip(-1)], 0))
        return self.decode(0.5 * (r[:b] + r[b:]))


class MultiViewCNN(nn.Module):
    """Shared-weight CNN over each 2-channel view, view max-pooling, FC layers (paper
    Table 3; no batch norm, as in the paper)."""

    def __init__(self, size: int, channels: list[int], fc: list[int], dropout: float):
        super().__init__()
        blocks: list[nn.Module] = []
        c = 2
        for w in channels:
            blocks += [nn.Conv2d(c, w, 3, padding=1), nn.PReLU(), nn.MaxPool2d(2)]
            c = w
        self.features = nn.Sequential(*blocks)
        self.flat = c * (size // 2 ** len(channels)) ** 2
        self.fc = mlp([self.flat, *fc], dropout, last_act=True) if fc else nn.Identity()
        self.out_dim = fc[-1] if fc else self.flat

    def forward(self, views: torch.Tensor) -> torch.Tensor:
        b = views.shape[0]
        f = self.features(views.flatten(0, 1))  # (B·V, C, s, s)
        f = f.reshape(b, -1, f.shape[1], f.shape[2], f.shape[3]).amax(dim=1)  # view pooling
        return self.fc(f.flatten(1))


class PointNet(nn.Module):
    """Shared FC layers per point, channel-wise max-pooling (paper Table 4)."""

    def __init__(self, widths: list[int], dropout: float):
        super().__init__()
        self.mlp = mlp([3, *widths], dropout=0.0, last_act=True)
        if dropout > 0:  # the paper's dropout before the last PReLU, placed after it here
            self.mlp.append(nn.Dropout(dropout))
        self.out_dim = widths[-1]

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        return self.mlp(points).amax(dim=1)


class ProbeNet(nn.Module):
    """The probes (B, K, n, 3) → (B, K·F): one point network (shared FC per point,
    max over the slab's points) for every slab, the K features kept in slab order
    (the slab's place along the bridge is part of what it says)."""

    def __init__(self, widths: list[int], probes: int = 4):
        super().__init__()
        self.mlp = mlp([3, *widths], dropout=0.0, last_act=True)
        self.out_dim = probes * widths[-1]

    def forward(self, probes: torch.Tensor) -> torch.Tensor:
        return self.mlp(probes).amax(dim=2).flatten(1)


#: Logits of the attribute head: the class counts of data.ATTRIBUTES, concatenated.
ATTRIBUTE_CLASSES = [4, 3, 3, 3, 2, 2, 7, 3]
ATTRIBUTE_LOGITS = sum(ATTRIBUTE_CLASSES)

#: Copy counts the attribute head regresses (data.COUNTS), as log n, after the logits.
NUM_COUNTS = 2


def count_features(log_n: torch.Tensor) -> torch.Tensor:
    """What the fusion sees of the head's log copy counts (B, NUM_COUNTS): log n / 5
    and n / 100 (n up to ~200), (B, 2 · NUM_COUNTS)."""
    n = torch.exp(log_n.clamp(max=7.0))
    return torch.cat([log_n / 5.0, n / 100.0], dim=1)


#: Slabs per sample (roi::PROBE_POSITIONS).
NUM_PROBES = 4
#: The profile (roi::profile_view): 2 × 16 channels (up, across) × 64 cells along.
PROFILE_CHANNELS, PROFILE_LENGTH = 32, 64


class ProfileNet(nn.Module):
    """The profile (B, 32, 64) → (B, out): two Conv1d–PReLU–MaxPool blocks along the
    bridge, flattened (where along the bridge matters) into one FC–PReLU."""

    def __init__(self, channels: int = 64, out: int = 256):
        super().__init__()
        self.net = nn.Sequential(
            nn.Conv1d(PROFILE_CHANNELS, channels, 3, padding=1),
            nn.PReLU(),
            nn.MaxPool1d(2),
            nn.Conv1d(channels, channels, 3, padding=1),
            nn.PReLU(),
            nn.MaxPool1d(2),
            nn.Flatten(),
            nn.Linear(channels * (PROFILE_LENGTH // 4), out),
            nn.PReLU(),
        )
        self.out_dim = out

    def forward(self, profile: torch.Tensor) -> torch.Tensor:
        return self.net(profile)


#: The deck strip (roi::deck_strip): 3 planes (the elevation; the plans of the band's
#: lower and upper halves) × 32 rows × 512 cells along, the encoder's (B, 96, 512).
STRIP_PLANES, STRIP_CHANNELS, STRIP_LENGTH = 3, 96, 512


#: The spectrum branch's features (StripNet with ``model.strip_spectrum``).
SPECTRUM_FEATURES = 64


class StripNet(nn.Module):
    """The deck strip (B, 96, 512), seen as three 32 × 512 images (elevation, plans) →
    (B, out): three Conv–PReLU–MaxPool(2) blocks (to 64 × 4 × 64 cells, a truss panel
    of 3–50 cells still a cell or more), then the mean over all cells (what repeats:
    a panel's web, per cell, whose rate counts the panels), the maximum, and the mean
    of 8 stretches along the half length (where along), into one FC–PReLU."""

    def __init__(self, out: int = 256, spectrum: bool = False):
        super().__init__()
        c = [STRIP_PLANES, 16, 32, 64]
        layers: list[nn.Module] = []
        for a, b in itertools.pairwise(c):
            layers += [nn.Conv2d(a, b, 3, padding=1), nn.PReLU(), nn.MaxPool2d(2)]
        self.conv = nn.Sequential(*layers)
        self.along = nn.AvgPool2d((4, 8))  # the 4 × 64 cells after the blocks → 1 × 8
        self.fc = nn.Sequential(nn.Linear(c[-1] * (2 + 8), out), nn.PReLU())
        self.out_dim = out
        self.spectrum = None
        if spectrum:
            # the DFT at 1 .. L/2 - 1 cycles as one fixed (L, 2K) matrix: cos | sin
            t = torch.arange(STRIP_LENGTH, dtype=torch.float64)
            k = torch.arange(1, STRIP_LENGTH // 2, dtype=torch.float64)
            ang = 2 * math.pi * t[:, None] * k[None, :] / STRIP_LENGTH
            basis = torch.cat([torch.cos(ang), torch.sin(ang)], dim=1).float()
            self.register_buffer("basis", basis, persistent=False)
            self.spectrum = nn.Sequential(
                nn.Linear(STRIP_PLANES * len(k), SPECTRUM_FEATURES), nn.PReLU()
            )
            self.out_dim += SPECTRUM_FEATURES

    def spectrum_of(self, strip: torch.Tensor) -> torch.Tensor:
        """(B, 96, 512) → (B, 3, 255): per plane, the DFT magnitudes of the column sums
        less their mean at 1 .. 255 cycles per half length, scaled to mean 1."""
        col = strip.reshape(strip.shape[0], STRIP_PLANES, -1, STRIP_LENGTH).sum(dim=2)
        col = col - col.mean(dim=2, keepdim=True)
        z = col @ self.basis
        n = z.shape[-1] // 2
        mag = torch.sqrt(z[..., :n] ** 2 + z[..., n:] ** 2 + 1e-12)
        return mag / (mag.mean(dim=2, keepdim=True) + 1e-6)

    def forward(self, strip: torch.Tensor) -> torch.Tensor:
        x = self.conv(strip.reshape(strip.shape[0], STRIP_PLANES, -1, STRIP_LENGTH))
        feats = [x.mean(dim=(2, 3)), x.amax(dim=(2, 3)), self.along(x).flatten(1)]
        out = self.fc(torch.cat(feats, dim=1))
        if self.spectrum is None:
            return out
        return torch.cat([out, self.spectrum(self.spectrum_of(strip).flatten(1))], dim=1)


class Encoder(nn.Module):
    """Multi-view CNN + point network (+ the probes' and the profile's networks when
    ``cfg.probe_points`` > 0, and the deck strip's with ``cfg.deck_strip``: roi's
    close-ups), fused by two FC layers into the root
    code.

    With ``cfg.attribute_head`` the features first go through the attribute head
    (FC–PReLU–FC to the logits of data.ATTRIBUTES, the generator's structural
    parameters, trained on them by ``loss.attributes``), and the fusion sees each
    attribute's softmax beside the features: the decoder is told the bridge's family,
    towers, cable planes, ... explicitly (with exactly those as its input, it reaches
    0.98 node accuracy teacher-forced, against 0.90 from the features alone)."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.mv = MultiViewCNN(cfg.view_size, cfg.mv_channels, cfg.mv_fc, cfg.dropout)
        self.pn = PointNet(cfg.point_widths, cfg.dropout)
        close = cfg.probe_points > 0
        self.probes = ProbeNet(cfg.probe_widths, NUM_PROBES) if close else None
        self.profile = ProfileNet() if close else None
        self.strip = (
            StripNet(spectrum=bool(cfg.strip_spectrum)) if close and cfg.deck_strip else None
        )
        base = self.mv.out_dim + self.pn.out_dim
        close_dim = self.probes.out_dim + self.profile.out_dim if close else 0
        if self.strip is not None:
            close_dim += self.strip.out_dim
        self.counts = NUM_COUNTS if cfg.attribute_head and cfg.attribute_counts else 0
        self.attributes = (
            nn.Sequential(
                nn.Linear(base + close_dim, 128),
                nn.PReLU(),
                nn.Linear(128, ATTRIBUTE_LOGITS + self.counts),
            )
            if cfg.attribute_head
            else None
        )
        # with the attribute head the close-ups reach the fusion through it only
        fused = base + (
            ATTRIBUTE_LOGITS + 2 * self.counts if cfg.attribute_head else close_dim
        )
        self.fusion = nn.Sequential(
            nn.Linear(fused, cfg.fusion_hidden),
            nn.Dropout(cfg.dropout),
            nn.PReLU(),
            nn.Linear(cfg.fusion_hidden, cfg.code_dim),
            nn.PReLU(),
        )

    def encode(
        self,
        views: torch.Tensor,
        points: torch.Tensor,
        probes: torch.Tensor | None = None,
        profile: torch.Tensor | None = None,
        strip: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """(root code, attribute logits or None).

        With the attribute head the two paths are trained apart: the head (and the
        probes' and profile's networks behind it) only by the attribute loss, on the
        views' and points' features held fixed; the fusion and the decoder by the tree
        loss, on the attributes' softmaxes held fixed. Trained jointly, the tree loss's
        gradients swamped the profile's (aux-pier accuracy 0.34 after 2 epochs, against
        0.93 for the profile's network trained on the attribute alone)."""
        base = [self.mv(views), self.pn(points)]
        close = []
        if self.probes is not None:
            if probes is None or profile is None:
                raise ValueError(
                    "this encoder takes probes (B, 4, n, 3) and profile (B, 32, 64) too"
                )
            close = [self.probes(probes), self.profile(profile)]
        if self.strip is not None:
            if strip is None:
                raise ValueError("this encoder takes the deck strip (B, 96, 512) too")
            close.append(self.strip(strip))
        if self.attributes is None:
            return self.fusion(torch.cat(base + close, dim=1)), None
        logits = self.attributes(torch.cat([b.detach() for b in base] + close, dim=1))
        probs, k = [], 0
        for n in ATTRIBUTE_CLASSES:
            probs.append(torch.softmax(logits[:, k : k + n].detach(), dim=1))
            k += n
        if self.counts:
            probs.append(count_features(logits[:, k : k + self.counts].detach()))
        return self.fusion(torch.cat(base + probs, dim=1)), logits

    def forward(
        self,
        views: torch.Tensor,
        points: torch.Tensor,
        probes: torch.Tensor | None = None,
        profile: torch.Tensor | None = None,
        strip: torch.Tensor | None = None,
    ) -> torch.Tensor:
        return self.encode(views, points, probes, profile, strip)[0]


class NodeClassifier(nn.Module):
    """Code → 3 logits; with ``root`` > 0 the tree's root code (``root`` floats) is
    read beside the node's (``model.node_cls_root``)."""

    def __init__(self, d: int, hidden: int, root: int = 0, norm: bool = False):
        super().__init__()
        self.root = root
        # a fixed standardisation of the input: a batch norm kept in eval mode (its
        # statistics set from the training codes, train.standardise_node_inputs; a
        # batch is one tree level, whose statistics are not the codes')
        self.norm = nn.BatchNorm1d(d + root) if norm else None
        self.net = mlp([d + root, hidden, 3])

    def forward(self, code: torch.Tensor, root: torch.Tensor | None = None) -> torch.Tensor:
        if self.root:
            if root is None:
                raise ValueError("this node classifier also reads the root code")
            code = torch.cat([code, root], 1)
        if self.norm is not None:
            b = self.norm
            code = F.batch_norm(
                code, b.running_mean, b.running_var, b.weight, b.bias, False, 0.0, b.eps
            )
        return self.net(code)


ShapeClassifier = NodeClassifier


class SplitHead(nn.Module):
    def __init__(self, d: int, hidden: int):
        super().__init__()
        self.net = mlp([d, hidden, 2 * d])
        self.d = d

    def forward(self, code: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        y = self.net(code)
        return y[:, : self.d], y[:, self.d :]


class SimilarHead(nn.Module):
    def __init__(self, d: int, hidden: int):
        super().__init__()
        self.net = mlp([d, hidden, d + 16])
        self.d = d
        self.register_buffer("scale", torch.tensor(SIMILAR_SCALE, dtype=torch.float32))

    def forward(self, code: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        y = self.net(code)
        return y[:, : self.d], y[:, self.d :] * self.scale


class ParamHead(nn.Module):
    """Two-layer FC to ``out`` shape parameters (cuboid 8, cylinder 7)."""

    def __init__(self, d: int, hidden: int, out: int):
        super().__init__()
        self.net = mlp([d, hidden, out])

    def forward(self, code: torch.Tensor) -> torch.Tensor:
        return self.net(code)


class IrregularHead(nn.Module):
    """Box (6: min, max corner) by FC; occupancy R³ by FC → (C, R/4, R/4, R/4) and two
    3D transposed convolutions (stride 2) up to R³."""

    def __init__(self, d: int, hidden: int, res: int, ch: int):
        super().__init__()
        self.res, self.ch, self.r0 = res, ch, res // 4
        self.box = mlp([d, hidden, 6])
        self.fc = nn.Sequential(nn.Linear(d, ch * self.r0**3), nn.PReLU())
        self.up = nn.Sequential(
            nn.ConvTranspose3d(ch, ch // 2, 4, stride=2, padding=1),
            nn.PReLU(),
            nn.ConvTranspose3d(ch // 2, 1, 4, stride=2, padding=1),
        )

    def logits(self, code: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        g = self.fc(code).reshape(-1, self.ch, self.r0, self.r0, self.r0)
        return self.box(code), self.up(g)[:, 0]

    def forward(self, code: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        box, occ = self.logits(code)
        return box, torch.sigmoid(occ)


class BridgeNet(nn.Module):
    """All networks of a bundle; ``networks()`` names them as docs/model-bundle.md does."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        d = cfg.code_dim
        self.cfg = cfg
        box = (cfg.bird_channels, cfg.bird_size, cfg.box_channels, cfg.box_fc, cfg.dropout)
        flags = {"coords": bool(cfg.box_coords), "tta": bool(cfg.box_tta)}
        self.obb_bird = BirdBoxNet(*box, **flags)
        self.obb_front = FrontBoxNet(*box, **flags)
        self.encoder = Encoder(cfg)
        self.node_cls = NodeClassifier(
            d, cfg.node_cls_hidden, d if cfg.node_cls_root else 0, bool(cfg.node_cls_norm)
        )
        self.split = SplitHead(d, cfg.split_hidden)
        self.similar = SimilarHead(d, cfg.similar_hidden)
        self.shape_cls = ShapeClassifier(d, cfg.shape_cls_hidden)
        self.cuboid = ParamHead(d, cfg.shape_hidden, 8)
        self.cylinder = ParamHead(d, cfg.shape_hidden, 7)
        self.irregular = IrregularHead(
            d, cfg.shape_hidden, cfg.occupancy_resolution, cfg.occupancy_channels
        )

    def networks(self) -> dict[str, nn.Module]:
        return {n: getattr(self, n) for n in NETWORK_NAMES}

    def tree_parameters(self):
        """Parameters of the encoder and decoder heads (everything but the box nets)."""
        for n in NETWORK_NAMES[2:]:
            yield from getattr(self, n).parameters()


NETWORK_NAMES = [
    "obb_bird",
    "obb_front",
    "encoder",
    "node_cls",
    "split",
    "similar",
    "shape_cls",
    "cuboid",
    "cylinder",
    "irregular",
]
