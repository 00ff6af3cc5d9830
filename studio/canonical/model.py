"""The canonical shadow CNN (paper Table 2) and its efficient variant.

Input: (B, C_in, N, N) float, the canonical mask and the illumination channel(s) in
[-1, 1]. Output: (B, 1, N, N) float in [-1, 1] (tanh); occupancy is ``(out + 1) / 2``.

Layout: a stem conv, ``n_down`` stride-2 encoder blocks down to an ``N / 2^n_down``
latent, ``n_transform`` large-kernel "shadow transformation" blocks there, ``n_down``
transposed-conv decoder blocks, and a 3x3 conv + tanh. Every block is
conv -> ReLU -> InstanceNorm. At N = 512 with a 32 x 32 latent, four 15 x 15
transforms and 64 latent channels this is the paper's ~3.8 M parameters.

The ``separable`` variant replaces each large kernel by a depthwise k x k conv and a
pointwise 1 x 1 conv (about k^2 times fewer weights and FLOPs in the latent).
``skips`` adds U-Net style encoder-decoder concatenations (not in the paper).
``prior`` adds one input channel, baseline (b)'s shadow (:mod:`studio.canonical.prior`;
not in the paper either).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from studio.canonical.illumination import VARIANTS

ARCH_VERSION = 1
# the ranges a stored config may take (the paper's model: n 512, 64 channels, 15x15 kernels)
LIMITS = {"n": (4, 4096), "in_channels": (1, 16), "base_channels": (1, 1024), "latent_channels": (1, 1024),
          "n_down": (0, 10), "latent_kernel": (1, 63), "n_transform": (0, 64), "version": (0, 10**6)}
MAX_PARAMETERS = 200_000_000
_FIELD_TYPES = {"int": int, "bool": bool, "str": str}


@dataclass(frozen=True)
class ModelConfig:
    """Everything that fixes the architecture (stored in every checkpoint).

    Attributes:
        n: texture size N (input and output are N x N).
        in_channels: 1 mask + the illumination maps (1 or 2) + 1 if ``prior``.
        base_channels: channels of the stem; doubled per encoder block up to ``latent_channels``.
        latent_channels: channels of the shadow transformation blocks.
        n_down: encoder blocks (latent side = n / 2**n_down).
        latent_kernel: kernel size of the shadow transformation blocks (odd).
        n_transform: number of shadow transformation blocks.
        separable: depthwise-separable large kernels (the efficient variant).
        skips: U-Net skip connections.
        illumination: the illumination variant the inputs were built with.
        prior: the last input channel is baseline (b)'s shadow on the canonical shadow plane.
        version: architecture code version.
    """

    n: int = 128
    in_channels: int = 2
    base_channels: int = 16
    latent_channels: int = 64
    n_down: int = 3
    latent_kernel: int = 7
    n_transform: int = 4
    separable: bool = False
    skips: bool = False
    illumination: str = "light"
    prior: bool = False
    version: int = ARCH_VERSION

    def __post_init__(self):
        self._check_fields()
        if self.n % (1 << self.n_down):
            raise ValueError(f"N = {self.n} is not divisible by 2^{self.n_down}")
        if self.latent_kernel % 2 == 0:
            raise ValueError(f"latent_kernel must be odd, got {self.latent_kernel}")

    def _check_fields(self) -> None:
        """ValueError for a field of the wrong type or outside :data:`LIMITS`, or a model past
        :data:`MAX_PARAMETERS` (a damaged checkpoint must not build a model that fills the memory)."""
        for f in fields(self):
            v, kind = getattr(self, f.name), _FIELD_TYPES[f.type]
            if not isinstance(v, kind) or (kind is int and isinstance(v, bool)):
                raise ValueError(f"{f.name} must be {kind.__name__}, got {v!r}"[:120])
            lo, hi = LIMITS.get(f.name, (v, v)) if kind is int else (v, v)
            if not lo <= v <= hi:
                raise ValueError(f"{f.name} must be in {lo}..{hi}, got {v}")
        if self.illumination not in VARIANTS:
            raise ValueError(f"illumination must be one of {', '.join(VARIANTS)}, got {self.illumination[:40]!r}")
        if self.parameter_estimate() > MAX_PARAMETERS:
            raise ValueError(f"the model would have about {self.parameter_estimate():.3g} parameters "
                             f"(more than {MAX_PARAMETERS:.0e})")

    def parameter_estimate(self) -> int:
        """An upper bound on the weights of :func:`build_model` (convs only; the biases and norms are few)."""
        c, k = self.latent_channels, self.latent_kernel
        transform = c * k * k + c * c if self.separable else c * c * k * k
        widest = max(c, self.base_channels)
        return (self.n_transform * transform + 2 * 2 * 16 * widest * widest * self.n_down
                + 9 * (self.in_channels + 2) * widest)

    @property
    def latent_size(self) -> int:
        return self.n >> self.n_down

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "ModelConfig":
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown model config keys {sorted(unknown)}")
        return cls(**d)

    @classmethod
    def paper(cls, n: int = 512, **kw) -> "ModelConfig":
        """The paper's Table 2 layout scaled to N (32 x 32 latent at 512; 15x15 kernels at >= 256)."""
        n_down = {512: 4, 256: 3, 128: 2}.get(n, 4)
        kernel = 15 if n >= 256 else 7
        return cls(n=n, n_down=n_down, latent_kernel=kernel, **kw)


def _block(nn, conv):
    return nn.Sequential(conv, nn.ReLU(inplace=True), nn.InstanceNorm2d(conv.out_channels, affine=True))


def _transform(nn, c: int, k: int, separable: bool):
    if not separable:
        return _block(nn, nn.Conv2d(c, c, k, padding=k // 2))
    return nn.Sequential(nn.Conv2d(c, c, k, padding=k // 2, groups=c),
                         *_block(nn, nn.Conv2d(c, c, 1)))


def build_model(cfg: ModelConfig):
    """A torch ``nn.Module`` for ``cfg`` (torch is imported here)."""
    import torch
    from torch import nn

    class ShadowNet(nn.Module):
        def __init__(self, cfg: ModelConfig):
            super().__init__()
            self.cfg = cfg
            chans = [min(cfg.base_channels << i, cfg.latent_channels) for i in range(cfg.n_down + 1)]
            chans[-1] = cfg.latent_channels
            self.stem = _block(nn, nn.Conv2d(cfg.in_channels, chans[0], 3, padding=1))
            self.down = nn.ModuleList(_block(nn, nn.Conv2d(chans[i], chans[i + 1], 4, stride=2, padding=1))
                                      for i in range(cfg.n_down))
            self.transform = nn.Sequential(*(_transform(nn, cfg.latent_channels, cfg.latent_kernel,
                                                        cfg.separable) for _ in range(cfg.n_transform)))
            mult = 2 if cfg.skips else 1
            self.up = nn.ModuleList(
                _block(nn, nn.ConvTranspose2d(chans[i + 1] * (mult if i + 1 < cfg.n_down else 1), chans[i],
                                              4, stride=2, padding=1))
                for i in reversed(range(cfg.n_down)))
            self.head = nn.Conv2d(chans[0] * mult, 1, 3, padding=1)

        def forward(self, x):
            feats = [self.stem(x)]
            for d in self.down:
                feats.append(d(feats[-1]))
            y = self.transform(feats[-1])
            for j, u in enumerate(self.up):
                level = self.cfg.n_down - 1 - j  # the resolution this block outputs
                y = u(y)
                if self.cfg.skips:
                    y = torch.cat([y, feats[level]], dim=1)
            return torch.tanh(self.head(y))

    return ShadowNet(cfg)


def count_parameters(model) -> int:
    return sum(p.numel() for p in model.parameters())


def forward_flops(cfg: ModelConfig) -> int:
    """Multiply-accumulates x 2 of one forward pass on one N x N input (convs only)."""
    import torch

    model = build_model(cfg)
    total = 0

    def hook(mod, inp, out):
        nonlocal total
        w = mod.weight
        if isinstance(mod, torch.nn.ConvTranspose2d):
            total += 2 * inp[0].numel() * w.shape[1] * w.shape[2] * w.shape[3]
        else:
            total += 2 * out.numel() * (w.shape[1] * w.shape[2] * w.shape[3])

    hooks = [m.register_forward_hook(hook) for m in model.modules()
             if isinstance(m, (torch.nn.Conv2d, torch.nn.ConvTranspose2d))]
    with torch.no_grad():
        model(torch.zeros(1, cfg.in_channels, cfg.n, cfg.n))
    for h in hooks:
        h.remove()
    return total
