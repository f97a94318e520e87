"""Frames for videos and pictures: upscaled wrist views beside scene renders."""

from __future__ import annotations

import numpy as np


def upscale(image: np.ndarray, height: int) -> np.ndarray:
    """Nearest-neighbour upscaling of an (h, w, 3) image to ``height`` rows."""
    k = max(1, height // image.shape[0])
    return np.kron(image, np.ones((k, k, 1), dtype=image.dtype))


def side_by_side(*images: np.ndarray, gap: int = 4) -> np.ndarray:
    height = max(i.shape[0] for i in images)
    padded = [np.pad(i, ((0, height - i.shape[0]), (0, gap), (0, 0)), constant_values=255)
              for i in images]
    return np.concatenate(padded, axis=1)[:, :-gap]
