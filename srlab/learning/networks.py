"""Network parts of Self-Replay: the deep spatial autoencoder and the MLP heads on its keypoints.

Every Self-Replay network (stage classifier, reach policy, reached classifier) looks at the wrist
image through a DSAE (Finn et al., 2016): a small conv net whose last feature maps are reduced by a
spatial soft-argmax to K image-plane keypoints, trained to reconstruct a downsampled grey image
from those keypoints alone, so the keypoints settle on the objects that move in the image.

Image-plane coordinates are normalised to [-1, 1] with x along the width and y along the height,
at pixel centres as in ``align_corners=False``: pixel column ``c`` of ``W`` has
``x = (2c + 1) / W - 1``. With that convention a feature map at any resolution (here the
stride-2 map) and the input image share coordinates, so keypoints can be drawn straight on it.
"""

from __future__ import annotations

from typing import Sequence

import torch
import torch.nn.functional as F
from hydra.utils import instantiate
from torch import nn

from srlab.config.base import INPUT_NORMS

# An encoder node (``network.encoder``) that names no other class.
DEFAULT_ENCODER = {"_target_": "srlab.learning.networks.DSAE"}
# ITU-R BT.601 luma weights, the usual grey conversion.
_LUMA = (0.299, 0.587, 0.114)
# channel_mean: where each channel's mean over the frame goes (2.5x it still fits under 1).
_NORMED_MEAN = 0.4
# chroma: added to every channel before the division, so that the colour of a black surface
# (its channels a few levels of 255, rounding noise) is read as grey.
_CHROMA_FLOOR = 4 / 255
# chroma_luma: a pixel's brightness is read against the brightest within this many pixels.
_LUMA_RADIUS = 4


def _pixel_centres(n: int) -> torch.Tensor:
    """(n,) normalised coordinates of the centres of ``n`` pixels."""
    return (2 * torch.arange(n, dtype=torch.float32) + 1) / n - 1


def frames_to_input(images, device: torch.device) -> torch.Tensor:
    """uint8 frames (B, H, W, 3) or (H, W, 3), numpy or torch, as rendered -> float
    (B, 3, H, W) in [0, 1] on ``device``: what every network here takes."""
    if hasattr(images, "flags") and not images.flags.writeable:
        # torch cannot wrap a read-only array without a warning; the copy is one small frame.
        images = images.copy()
    images = torch.as_tensor(images)
    if images.dtype != torch.uint8:
        raise TypeError(f"images must be uint8 as rendered, got {images.dtype}")
    if images.dim() == 3:
        images = images.unsqueeze(0)
    # (from a pinned batch the copy to a GPU overlaps with the work queued before it)
    return images.to(device, non_blocking=images.is_pinned()).permute(0, 3, 1, 2).float().div_(255)


def luma(images: torch.Tensor) -> torch.Tensor:
    """float (B, 3, H, W) -> (B, 1, H, W): each pixel's grey value (:data:`_LUMA` weights)."""
    return (images * images.new_tensor(_LUMA).view(1, 3, 1, 1)).sum(dim=1, keepdim=True)


def _window_max(x: torch.Tensor, radius: int, dim: int) -> torch.Tensor:
    """Max over each element's window of ``2 * radius + 1`` along ``dim`` (beyond the ends
    counts as -inf): maxima of windows doubled in width, then two overlapping ones."""
    size, width = x.shape[dim], 2 * radius + 1
    fill = x.new_full((*x.shape[:dim], radius, *x.shape[dim + 1:]), float("-inf"))
    m, covered = torch.cat([fill, x, fill], dim), 1
    while 2 * covered <= width:
        n = m.shape[dim] - covered
        m, covered = torch.maximum(m.narrow(dim, 0, n), m.narrow(dim, covered, n)), 2 * covered
    return torch.maximum(m.narrow(dim, 0, size), m.narrow(dim, width - covered, size))


def local_max(images: torch.Tensor, radius: int) -> torch.Tensor:
    """float (B, C, H, W): each pixel's maximum over the (2 radius + 1)^2 square around it,
    what ``F.max_pool2d(images, 2 * radius + 1, stride=1, padding=radius)`` gives, in two
    passes of log2 steps (a 64x64 batch of 64 in 1 ms against its 43 on one CPU thread)."""
    return _window_max(_window_max(images, radius, 3), radius, 2)


def normalise_input(images: torch.Tensor, norm: str) -> torch.Tensor:
    """float (B, 3, H, W) in [0, 1] -> the same shape and range, normalised by ``norm``:
    "none" (as rendered, the paper), "channel_mean" (each frame's channels scaled so that
    their mean over the frame is 0.4, then clipped to [0, 1]), "chroma" (each pixel's
    channels divided by its largest one) or "chroma_luma" (chroma times the pixel's luma
    over the brightest luma within ``_LUMA_RADIUS`` pixels).

    A light made brighter, dimmer or tinted scales the matte table, most of every frame, by
    one factor per channel, which channel_mean divides out; the shading of the objects' sides
    it changes only in part. Every light of the scenes is white and matte (no specular part),
    so a pixel is its surface's colour times one shading factor, whatever the lights'
    directions and brightness: chroma divides that factor out at every pixel, the sides of
    the objects included, and keeps the colour (what tells the objects from the table and
    from each other; a grey and a black surface become the same). chroma_luma gives back
    what tells a black surface from a grey one beside it (a hole in a block, a pan's inside)
    as the ratio of their brightness, which a light does not change where the two face the
    same way (a block's top and the table) and does change between a top and a side."""
    if norm == "none":
        return images
    if norm in ("chroma", "chroma_luma"):
        lifted = images + _CHROMA_FLOOR
        chroma = lifted / lifted.amax(dim=1, keepdim=True)
        if norm == "chroma":
            return chroma
        grey = luma(lifted)
        around = local_max(grey, _LUMA_RADIUS)
        return chroma * (grey / around)
    if norm != "channel_mean":
        raise ValueError(f"input norm must be one of {INPUT_NORMS}, got {norm!r}")
    mean = images.mean(dim=(2, 3), keepdim=True).clamp_min(1e-3)
    return (images * (_NORMED_MEAN / mean)).clamp_(0, 1)


class SpatialSoftArgmax(nn.Module):
    """Expected image-plane location of each feature channel under a softmax over its pixels.

    ``temperature`` divides the features before the softmax; lower is sharper. Finn et al. learn
    it, which lets the DSAE trade keypoint precision against gradient spread during training.
    """

    def __init__(self, height: int, width: int, temperature: float = 1.0, learnable: bool = True):
        super().__init__()
        if temperature <= 0:
            raise ValueError(f"temperature must be positive, got {temperature}")
        self.height, self.width = height, width
        ys, xs = torch.meshgrid(_pixel_centres(height), _pixel_centres(width), indexing="ij")
        # (H*W, 2) grid of (x, y), so one matmul turns the softmax weights into coordinates.
        self.register_buffer("grid", torch.stack([xs, ys], dim=-1).reshape(-1, 2), persistent=False)
        log_temperature = torch.tensor(float(temperature)).log()
        if learnable:
            # Learned in log space so it stays positive.
            self.log_temperature = nn.Parameter(log_temperature)
        else:
            self.register_buffer("log_temperature", log_temperature)

    @property
    def temperature(self) -> torch.Tensor:
        return self.log_temperature.exp()

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        """features: float (B, K, H, W) -> keypoints: float (B, K, 2), (x, y) in [-1, 1]."""
        b, k, h, w = features.shape
        if (h, w) != (self.height, self.width):
            raise ValueError(f"feature maps are {h}x{w}, this layer was built for "
                             f"{self.height}x{self.width}")
        weights = torch.softmax(features.reshape(b, k, h * w) / self.temperature, dim=-1)
        return weights @ self.grid


class MLPHead(nn.Module):
    """Fully connected ReLU net: (B, in_dim) -> (B, out_dim), linear output."""

    def __init__(self, in_dim: int, out_dim: int, hidden: Sequence[int] = (256, 256)):
        super().__init__()
        layers: list[nn.Module] = []
        width = in_dim
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ReLU(inplace=True)]
            width = h
        layers.append(nn.Linear(width, out_dim))
        self.net = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


def _norm_groups(channels: int, most: int = 8) -> int:
    return next(g for g in range(min(most, channels), 0, -1) if channels % g == 0)


class DSAE(nn.Module):
    """Deep spatial autoencoder: RGB image -> K keypoints, and a grey reconstruction from them.

    Encoder: ``len(channels)`` conv layers (the first stride 2) with GroupNorm and ReLU, a last
    conv to ``keypoints`` maps, then :class:`SpatialSoftArgmax`. GroupNorm rather than BatchNorm
    because Self-Replay trains each stage's networks on that stage's share of a batch, which can
    be a handful of frames, and runs them one frame at a time in the control loop; GroupNorm
    behaves the same at every batch size and in train and eval mode.

    Decoder: an MLP from the 2K coordinates to a ``recon_size`` x ``recon_size`` grey image in
    [0, 1]; it sees nothing but the keypoints, which is what makes them informative.
    """

    def __init__(self, keypoints: int, image_size: int = 64, recon_size: int = 32,
                 channels: Sequence[int] = (32, 32)):
        super().__init__()
        if not channels:
            raise ValueError("channels needs at least one conv layer")
        self.keypoints, self.image_size, self.recon_size = keypoints, image_size, recon_size
        layers: list[nn.Module] = []
        width = 3
        for i, c in enumerate(channels):
            # A wide strided first layer halves the resolution while still seeing whole edges.
            kernel, stride = (5, 2) if i == 0 else (3, 1)
            layers += [nn.Conv2d(width, c, kernel, stride, padding=kernel // 2, bias=False),
                       nn.GroupNorm(_norm_groups(c), c),
                       nn.ReLU(inplace=True)]
            width = c
        layers.append(nn.Conv2d(width, keypoints, 3, padding=1))
        self.encoder = nn.Sequential(*layers)
        feature_size = (image_size + 1) // 2
        self.soft_argmax = SpatialSoftArgmax(feature_size, feature_size)
        self.decoder = MLPHead(2 * keypoints, recon_size * recon_size, hidden=(256,))

    def encode(self, images: torch.Tensor) -> torch.Tensor:
        """images: float (B, 3, H, W) in [0, 1] -> keypoints (B, K, 2), (x, y) in [-1, 1]."""
        return self.soft_argmax(self.encoder(images))

    def decode(self, keypoints: torch.Tensor) -> torch.Tensor:
        """keypoints (B, K, 2) -> reconstruction (B, 1, r, r) in [0, 1]."""
        flat = self.decoder(keypoints.flatten(1))
        return torch.sigmoid(flat).view(-1, 1, self.recon_size, self.recon_size)

    def forward(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """images: float (B, 3, H, W) in [0, 1] -> (keypoints (B, K, 2), recon (B, 1, r, r))."""
        keypoints = self.encode(images)
        return keypoints, self.decode(keypoints)

    def recon_target(self, images: torch.Tensor) -> torch.Tensor:
        """images: float (B, 3, H, W) in [0, 1] -> grey (B, 1, r, r), area-downsampled."""
        return F.interpolate(luma(images), size=(self.recon_size, self.recon_size), mode="area")


def build_encoder(node: dict | None, keypoints: int, image_size: int) -> nn.Module:
    """The encoder a ``network.encoder`` node names (None: :data:`DEFAULT_ENCODER`), with
    the task's keypoints and the image size it sees."""
    return instantiate(node or DEFAULT_ENCODER, keypoints=keypoints, image_size=image_size,
                       _convert_="all")
