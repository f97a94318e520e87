"""The augmentations' fast code draws exactly what the plain numpy of its first version drew,
frame by frame, for the same generator: a collection trained before the speed-up trains the
same after it. The references below are that first version (with its unchanged ``_paste``),
kept here as the specification."""

import numpy as np
import pytest

from srlab.data.dataset import pack_segments, segment_classes, segment_groups
from srlab.learning.augment import (_median_colour, _paste, _with_edges, paste_distractors,
                                    shuffle_groups, shuffle_others)


def _reference_shuffle_others(image, segments, rng):
    classes = segment_classes(segments)
    table = classes == 0
    if not (classes == 1).any() or not table.any():
        return image
    others = _with_edges(classes == 1, table)
    out = image.copy()
    out[others] = np.median(image[table], axis=0).astype(np.uint8)
    if rng.random() < 0.5:
        _paste(out, image, others, table | others, rng)
    return out


def _reference_shuffle_groups(image, segments, rng):
    groups = segment_groups(segments)
    ids = [int(g) for g in np.unique(groups) if 0 < g < 63]
    table = groups == 0
    if not ids or not table.any():
        return image
    masks = {g: _with_edges(groups == g, table) for g in ids}
    free = table | np.isin(groups, ids)
    out = image.copy()
    fill = np.median(image[table], axis=0).astype(np.uint8)
    for mask in masks.values():
        out[mask] = fill
    for g in rng.permutation(ids):
        free &= ~_paste(out, image, masks[g], free, rng, move=rng.random() >= 0.5)
    return out


def _reference_paste_distractors(image, segments, rng, most=4):
    table = segment_classes(segments) == 0
    h, w = table.shape
    taken = np.pad(~table, 1)
    table = ~np.any([taken[dy:dy + h, dx:dx + w] for dy in range(3) for dx in range(3)], axis=0)
    if not table.any():
        return image
    out = image.copy()
    yy, xx = np.mgrid[0:h, 0:w]
    free = np.flatnonzero(table)
    for _ in range(int(rng.integers(1, most + 1))):
        cy, cx = divmod(int(free[rng.integers(len(free))]), w)
        ry, rx = rng.uniform(1.5, 7, 2)
        if rng.random() < 0.5:
            shape = ((yy - cy) / ry) ** 2 + ((xx - cx) / rx) ** 2 <= 1
        else:
            shape = (np.abs(yy - cy) <= ry) & (np.abs(xx - cx) <= rx)
        out[shape & table] = rng.integers(0, 256, 3).astype(np.uint8)
    return out


def _scene(rng, size=64):
    """A frame like a rendered one: a shaded table, blocks of other objects (class 1, each its
    own group), the reference and the gripper (class 2), some touching the image's edges."""
    image = (rng.integers(90, 140, 3) + rng.integers(-6, 7, (size, size, 1))).astype(np.uint8)
    classes = np.zeros((size, size), np.uint8)
    groups = np.zeros((size, size), np.uint8)
    for k in range(int(rng.integers(0, 5))):
        y, x = rng.integers(-4, size, 2)
        hh, ww = rng.integers(2, 20, 2)
        box = (slice(max(0, y), y + hh), slice(max(0, x), x + ww))
        image[box] = rng.integers(0, 256, 3)
        classes[box] = 1 if k else 2
        groups[box] = k + 1
    return image, pack_segments(classes, groups, 5)


@pytest.mark.parametrize("fast, reference", [
    (shuffle_others, _reference_shuffle_others),
    (shuffle_groups, _reference_shuffle_groups),
    (paste_distractors, _reference_paste_distractors),
])
def test_fast_augmentations_draw_what_the_reference_drew(fast, reference):
    scenes = np.random.default_rng(7)
    for k in range(150):
        image, segments = _scene(scenes)
        got = fast(image, segments, np.random.default_rng(k))
        want = reference(image, segments, np.random.default_rng(k))
        np.testing.assert_array_equal(got, want, err_msg=f"scene {k}")


def test_median_colour_is_numpys_median_truncated():
    rng = np.random.default_rng(3)
    for n_true in (1, 2, 3, 4, 100, 4095, 4096):
        image = rng.integers(0, 256, (64, 64, 3)).astype(np.uint8)
        where = np.zeros(64 * 64, bool)
        where[rng.choice(64 * 64, n_true, replace=False)] = True
        where = where.reshape(64, 64)
        np.testing.assert_array_equal(_median_colour(image, where),
                                      np.median(image[where], axis=0).astype(np.uint8))
