"""Pictures of what a DSAE sees: each frame, its reconstruction, and its keypoints as dots."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F


@torch.no_grad()
def keypoint_figure(module, images: np.ndarray | torch.Tensor, net: str = "stage",
                    scale: int = 4) -> np.ndarray:
    """What ``net``'s DSAE in ``module`` (a :class:`srlab.learning.learner.SelfReplayModule`)
    sees, for up to 4 frames.

    images: uint8 (B, H, W, 3) -> uint8 (n * H * scale, 3 * W * scale, 3), n = min(B, 4);
    one row per frame: the frame, the DSAE's grey reconstruction, the frame with its
    keypoints as coloured dots (keypoint i has the same colour in every row).
    """
    encoder = module.encoder(net)
    frames = images.cpu().numpy() if isinstance(images, torch.Tensor) else np.asarray(images)
    frames = frames[None] if frames.ndim == 3 else frames[:4]
    was_training = module.training
    module.eval()
    try:
        keypoints, reconstruction = encoder(module.net_input(net, module.images_to_input(frames)))
    finally:
        module.train(was_training)
    n, h, w, _ = frames.shape
    reconstruction = F.interpolate(reconstruction, size=(h, w), mode="nearest")
    grey = (reconstruction[:, 0] * 255).round().clamp(0, 255).byte().cpu().numpy()
    keypoints = keypoints.cpu().numpy()
    colours = _hue_wheel(keypoints.shape[1])
    rows = []
    for i in range(n):
        row = np.concatenate([frames[i], np.repeat(grey[i, :, :, None], 3, 2), frames[i]], 1)
        row = row.repeat(scale, axis=0).repeat(scale, axis=1)
        _draw_dots(row[:, 2 * w * scale:], keypoints[i], colours, radius=max(scale - 1, 1))
        rows.append(row)
    return np.ascontiguousarray(np.concatenate(rows, axis=0))


def _hue_wheel(k: int) -> np.ndarray:
    """(k, 3) uint8 fully saturated colours at evenly spaced hues."""
    hue = np.arange(k) / k * 6
    rgb = np.stack([np.abs(hue - 3) - 1, 2 - np.abs(hue - 2), 2 - np.abs(hue - 4)], -1)
    return (np.clip(rgb, 0, 1) * 255).astype(np.uint8)


def _draw_dots(panel: np.ndarray, keypoints: np.ndarray, colours: np.ndarray, radius: int) -> None:
    """Paint discs in place on panel (H, W, 3) at keypoints (K, 2), (x, y) in [-1, 1]."""
    h, w, _ = panel.shape
    # Pixel-centre convention of srlab.learning.networks: x = -1 is the left edge of column 0.
    cx = (keypoints[:, 0] + 1) / 2 * w - 0.5
    cy = (keypoints[:, 1] + 1) / 2 * h - 0.5
    ys, xs = np.ogrid[:h, :w]
    for x, y, colour in zip(cx, cy, colours):
        panel[(xs - x) ** 2 + (ys - y) ** 2 <= radius ** 2] = colour
