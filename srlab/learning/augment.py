"""What training does to a self-collected frame: the other objects moved, colours jittered,
distractor shapes pasted, the object groups moved apart (:class:`Augmentation`).

Every function takes a uint8 (H, W, 3) frame as rendered, its packed segments
(:func:`srlab.data.dataset.pack_segments`, from the simulator's segmentation at collection) and a
generator, and returns a new frame; the segments only shape the training data, the networks
never see them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from srlab.data.dataset import FIXED_GROUP, segment_classes, segment_groups


def _with_edges(mask: np.ndarray, table: np.ndarray) -> np.ndarray:
    """``mask`` and the table pixels beside it: in an anti-aliased image (robot.supersample)
    those hold the object's blended edge, which erasing the mask alone leaves as a ghost."""
    grown = mask.copy()
    grown[1:] |= mask[:-1]
    grown[:-1] |= mask[1:]
    grown[:, 1:] |= mask[:, :-1]
    grown[:, :-1] |= mask[:, 1:]
    return mask | (grown & table)


def _beside(mask: np.ndarray) -> np.ndarray:
    """``mask`` grown by its 8 neighbours (a 3x3 dilation; outside the image counts as not)."""
    rows = mask.copy()
    rows[1:] |= mask[:-1]
    rows[:-1] |= mask[1:]
    grown = rows.copy()
    grown[:, 1:] |= rows[:, :-1]
    grown[:, :-1] |= rows[:, 1:]
    return grown


def _median_colour(image: np.ndarray, where: np.ndarray) -> np.ndarray:
    """(3,) uint8: ``np.median(image[where], axis=0)`` truncated to uint8, from per-channel
    histograms (no gather, no sort; the same value, a 64x64 frame's in a tenth of the time).
    ``where`` must hold at least one pixel."""
    flat_where = where.reshape(-1)
    n = int(flat_where.sum())
    # np.median of n values: the middle one, or the mean of the two middle ones when n is even.
    ranks = np.array([(n - 1) // 2, n // 2])
    out = np.empty(3, np.uint8)
    for c in range(3):
        # Pixels outside ``where`` land in bins 256..511, which are dropped.
        counts = np.bincount(image[..., c].reshape(-1) + (~flat_where) * 256, minlength=512)
        low, high = np.searchsorted(np.cumsum(counts[:256]), ranks, side="right")
        out[c] = (int(low) + int(high)) // 2
    return out


def _paste(out: np.ndarray, image: np.ndarray, mask: np.ndarray, allowed: np.ndarray,
           rng: np.random.Generator, move: bool = True) -> np.ndarray:
    """Copy ``image``'s ``mask`` pixels into ``out``, shifted by up to half the image (or in
    place if not ``move``), where ``allowed``; returns the pixels written."""
    h, w = mask.shape
    dy, dx = (rng.integers(-h // 2, h // 2 + 1), rng.integers(-w // 2, w // 2 + 1)) if move \
        else (0, 0)
    src_y, dst_y = slice(max(0, -dy), min(h, h - dy)), slice(max(0, dy), min(h, h + dy))
    src_x, dst_x = slice(max(0, -dx), min(w, w - dx)), slice(max(0, dx), min(w, w + dx))
    written = np.zeros_like(mask)
    written[dst_y, dst_x] = mask[src_y, src_x] & allowed[dst_y, dst_x]
    out[written] = image[src_y, src_x][written[dst_y, dst_x]]
    return written


def shuffle_others(image: np.ndarray, segments: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Erase the objects a stage is not about and, half the time, paste them back shifted by up
    to half the image (onto table only, never over the reference or the gripper): where they
    are in the image then tells nothing about the label.

    image (H, W, 3) uint8; segments (H, W) uint8 (:func:`srlab.data.dataset.pack_segments`).
    """
    classes = segment_classes(segments)
    table = classes == 0
    if not (classes == 1).any() or not table.any():
        return image
    others = _with_edges(classes == 1, table)
    out = image.copy()
    np.copyto(out, _median_colour(image, table), where=others[..., None])
    if rng.random() < 0.5:
        _paste(out, image, others, table | others, rng)
    return out


def shuffle_groups(image: np.ndarray, segments: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Each object group (objects that touch or overlap, :func:`srlab.collectors.collect.object_groups`)
    erased and, independently, half the time put back shifted by up to half the image, the
    others where they were (onto table only, never over the gripper, its load or a group
    already put back): what a group looks like stays (a block in its zone, one on another),
    where the groups stand relative to each other, which the one scene never varies and a
    test scene always does, tells the stage network nothing.

    image (H, W, 3) uint8; segments (H, W) uint8 (:func:`srlab.data.dataset.pack_segments`)."""
    groups = segment_groups(segments)
    ids = [int(g) for g in np.unique(groups) if 0 < g < FIXED_GROUP]
    table = groups == 0
    if not ids or not table.any():
        return image
    masks = {g: _with_edges(groups == g, table) for g in ids}
    free = table | np.isin(groups, ids)
    out = image.copy()
    fill = _median_colour(image, table)
    for mask in masks.values():
        np.copyto(out, fill, where=mask[..., None])
    for g in rng.permutation(ids):
        free &= ~_paste(out, image, masks[g], free, rng, move=rng.random() >= 0.5)
    return out


def jitter_colours(image: np.ndarray, amount: float, rng: np.random.Generator) -> np.ndarray:
    """Scale brightness by up to ``amount`` (a fraction), each channel by up to a further third
    of it, and multiply by a linear ramp in a random direction, 1 + up to ``amount`` times the
    distance from the centre in image widths: what a light moved to another side or made
    brighter does to a matte scene, to first order.

    image (H, W, 3) uint8."""
    h, w, _ = image.shape
    gain = 1 + rng.uniform(-amount, amount) + rng.uniform(-amount, amount, 3) / 3
    angle = rng.uniform(0, 2 * np.pi)
    yy, xx = np.mgrid[0:h, 0:w]
    ramp = ((xx - w / 2) * np.cos(angle) + (yy - h / 2) * np.sin(angle)) / max(h, w)
    scale = gain[None, None, :] * (1 + rng.uniform(0, amount) * ramp)[..., None]
    return np.clip(image * scale, 0, 255).astype(np.uint8)


def _paste_shapes(image: np.ndarray, segments: np.ndarray, rng: np.random.Generator, most: int,
                  paint) -> np.ndarray:
    """``image`` with 1 to ``most`` shapes painted on table pixels only, never over an object
    or the gripper nor the table pixels beside them (an object's edge blends into the 8 table
    pixels around each of its own); ``paint(out, table, cy, cx, rng)`` paints one shape centred
    on table pixel (cy, cx), drawing its own numbers from ``rng`` after the centre's."""
    table = ~_beside(~(segment_classes(segments) == 0))
    if not table.any():
        return image
    out = image.copy()
    free, w = np.flatnonzero(table), table.shape[1]
    for _ in range(int(rng.integers(1, most + 1))):
        cy, cx = divmod(int(free[rng.integers(len(free))]), w)
        paint(out, table, cy, cx, rng)
    return out


def _window(shape: tuple[int, ...], cy: int, cx: int, ry: int, rx: int):
    """The (rows, columns) slices within ry, rx of (cy, cx), cut to an image of ``shape``."""
    return (slice(max(0, cy - ry), min(shape[0], cy + ry + 1)),
            slice(max(0, cx - rx), min(shape[1], cx + rx + 1)))


def _flat_shape(out, table, cy, cx, rng) -> None:
    ry, rx = rng.uniform(1.5, 7, 2)
    # The shape lies within ry, rx of its centre: drawn in that window only.
    ys, xs = _window(table.shape, cy, cx, int(ry), int(rx))
    yy, xx = np.ogrid[ys, xs]
    if rng.random() < 0.5:
        shape = ((yy - cy) / ry) ** 2 + ((xx - cx) / rx) ** 2 <= 1
    else:
        shape = (np.abs(yy - cy) <= ry) & (np.abs(xx - cx) <= rx)
    np.copyto(out[ys, xs], rng.integers(0, 256, 3).astype(np.uint8),
              where=(shape & table[ys, xs])[..., None])


def _shaded_shape(out, table, cy, cx, rng) -> None:
    ru, rv = rng.uniform(1.5, 12), rng.uniform(1.5, 6)  # half length, half width
    turn, light = rng.uniform(0, np.pi, 2) * (1, 2)
    kind = int(rng.integers(3))  # ellipse, box, rounded bar
    colour = rng.uniform(0, 255, 3)
    shade, gloss = rng.uniform(0, 0.67), rng.random() < 0.5
    r = int(np.ceil(ru))
    ys, xs = _window(table.shape, cy, cx, r, r)
    yy, xx = np.ogrid[ys, xs]
    u = (xx - cx) * np.cos(turn) + (yy - cy) * np.sin(turn)
    v = (yy - cy) * np.cos(turn) - (xx - cx) * np.sin(turn)
    if kind == 0:
        inside = (u / ru) ** 2 + (v / rv) ** 2 <= 1
    elif kind == 1:
        inside = (np.abs(u) <= ru) & (np.abs(v) <= rv)
    else:
        inside = (np.maximum(np.abs(u) - (ru - rv), 0) ** 2 + v ** 2) <= rv ** 2
    # Lambert to first order: brightest on the side the light comes from.
    toward = ((xx - cx) * np.cos(light) + (yy - cy) * np.sin(light)) / max(ru, 1.0)
    lit = np.clip(1 - shade * (1 - np.clip(toward, -1, 1)) / 2, 0, 1)
    pixels = colour * lit[..., None]
    if gloss:
        spot = (xx - cx - 0.5 * ru * np.cos(light)) ** 2 + (yy - cy - 0.5 * ru * np.sin(light)) ** 2
        pixels = pixels + (255 - pixels) * np.exp(-spot / (0.1 * ru * rv + 0.5))[..., None]
    where = np.broadcast_to(inside & table[ys, xs], lit.shape)
    np.copyto(out[ys, xs], np.clip(pixels, 0, 255).astype(np.uint8), where=where[..., None])


def paste_distractors(image: np.ndarray, segments: np.ndarray, rng: np.random.Generator,
                      most: int = 4) -> np.ndarray:
    """Paint 1 to ``most`` flat shapes (ellipses and rectangles, 3 to 14 pixels across, of any
    colour) onto table pixels only, never over an object or the gripper nor the table pixels
    beside them (in an anti-aliased image those hold the object's blended edge, where its
    sub-pixel position is read): objects that no task has, as test-time distractors are.

    image (H, W, 3) uint8; segments (H, W) uint8 (:func:`srlab.data.dataset.pack_segments`)."""
    return _paste_shapes(image, segments, rng, most, _flat_shape)


def paste_shaded_distractors(image: np.ndarray, segments: np.ndarray, rng: np.random.Generator,
                             most: int = 4) -> np.ndarray:
    """:func:`paste_distractors` with shaded shapes: turned ellipses, boxes and rounded bars
    3 to 24 pixels long, of any colour, darker away from a light in a random direction (down
    to a third as bright) and, half of them, with a highlight where it falls. What a 3-D object
    no task has looks like from the wrist camera, to first order: a real one is lit from one
    side and can be as long as a third of the view."""
    return _paste_shapes(image, segments, rng, most, _shaded_shape)


DISTRACTOR_STYLES = {"flat": paste_distractors, "shaded": paste_shaded_distractors}


@dataclass(frozen=True)
class Augmentation:
    """What training does to a frame, each drawn per frame with its probability:
    ``shuffle_others`` (:func:`shuffle_others`, the reaching nets' image only),
    ``colour_jitter`` (the amount of :func:`jitter_colours`, every frame; 0 off) and
    ``distractors`` (the share of frames given pasted shapes, ``distractor_style``'s:
    :func:`paste_distractors` or :func:`paste_shaded_distractors`) and
    ``stage_shuffle`` (the share of the stage net's images given :func:`shuffle_groups`).
    All 0: the frames exactly as collected, as in the paper."""

    shuffle_others: float = 0.0
    colour_jitter: float = 0.0
    distractors: float = 0.0
    stage_shuffle: float = 0.0
    distractor_style: str = "flat"

    @classmethod
    def of(cls, network) -> "Augmentation":
        """The augmentation a network config (``cfg.network``) asks for."""
        return cls(network.shuffle_others, network.colour_jitter, network.distractors,
                   network.stage_shuffle, network.distractor_style)

    def __bool__(self) -> bool:
        return bool(self.shuffle_others or self.colour_jitter or self.distractors
                    or self.stage_shuffle)

    def apply(self, image: np.ndarray, segments: np.ndarray,
              rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(the reaching nets' image, the stage net's image) of one frame."""
        stage_image = image
        if self.distractors and rng.random() < self.distractors:
            stage_image = DISTRACTOR_STYLES[self.distractor_style](stage_image, segments, rng)
        if self.colour_jitter:
            stage_image = jitter_colours(stage_image, self.colour_jitter, rng)
        image = stage_image
        if self.shuffle_others and rng.random() < self.shuffle_others:
            # The shapes and the light stay; only where the other objects are changes.
            image = shuffle_others(image, segments, rng)
        if self.stage_shuffle and rng.random() < self.stage_shuffle:
            stage_image = shuffle_groups(stage_image, segments, rng)
        return image, stage_image
