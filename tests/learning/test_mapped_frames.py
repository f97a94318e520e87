"""Training from memory-mapped frames (``trainer.frames=mapped``): the same frames and batches as
from memory, with memory that stays flat in the dataset's size."""

import tracemalloc

import numpy as np
import pytest

from srlab.config import LabelConfig
from srlab.data.dataset import MAPPED_DIR, DatasetError, TrajectoryStore
from srlab.learning.augment import Augmentation
from srlab.learning.datamodule import FrameDataset, SelfReplayDataModule

LIMITS = np.array([0.1, 0.1, 0.1, 0.8])
AUGMENT = Augmentation(shuffle_others=1.0, colour_jitter=0.2, distractors=0.5)


def fill(store: TrajectoryStore, trajectories: int, length: int = 20, size: int = 32,
         seed: int = 0) -> None:
    """Trajectories of random frames, two stages, with table, other-object and object pixels."""
    rng = np.random.default_rng(seed)
    for k in range(trajectories):
        segments = np.zeros((length, size, size), np.uint8)
        segments[:, 4:10, 4:10] = 1 | (1 << 2)   # another object, group 1
        segments[:, 16:24, 16:24] = 2 | (2 << 2)  # the reference, group 2
        poses = rng.normal(0, 0.02, (length, 4))
        store.write(k % 2, k // 2, rng.integers(0, 256, (length, size, size, 3), dtype=np.uint8),
                    poses, np.zeros(4), segments)


def test_a_mapped_load_holds_the_same_frames_read_only(tmp_path):
    store = TrajectoryStore(tmp_path)
    fill(store, 6)
    kept, mapped = store.load(), store.load(mapped=True)
    for key in ("images", "segments", "poses", "bottlenecks", "stages", "trajectories"):
        np.testing.assert_array_equal(getattr(mapped, key), getattr(kept, key))
    assert isinstance(mapped.images, np.memmap) and not mapped.images.flags.writeable
    assert isinstance(mapped.segments, np.memmap)
    # A later load (the active collector's next round) leaves the earlier maps as they were.
    fill(store, 8, seed=1)
    again = store.load(mapped=True)
    assert len(again) == 8 * 20
    np.testing.assert_array_equal(mapped.images, kept.images)
    assert not (tmp_path / MAPPED_DIR / "images.npy.tmp").exists()


def test_mapped_frames_give_the_same_training_items(tmp_path):
    store = TrajectoryStore(tmp_path)
    fill(store, 6)
    index = np.arange(0, 120, 3)
    sets = [FrameDataset(store.load(mapped=m), index, LabelConfig(), LIMITS, (0.005, 10),
                         AUGMENT, seed=4) for m in (False, True)]
    assert not isinstance(sets[0].images, np.memmap) and isinstance(sets[1].images, np.memmap)
    for epoch in (0, 1):
        for data in sets:
            data.epoch = epoch
        for i in range(len(index)):
            a, b = sets[0][i], sets[1][i]
            for key in a:
                np.testing.assert_array_equal(a[key].numpy(), b[key].numpy(), err_msg=key)


def test_trainer_frames_reach_the_datamodule_and_auto_keeps_a_small_dataset_in_memory(tmp_path):
    store = TrajectoryStore(tmp_path / "dataset")
    fill(store, 6)
    assert not store.maps_frames("auto") and store.maps_frames("mapped")
    assert not store.maps_frames("memory")
    for frames, mapped in (("mapped", True), ("auto", False)):
        data = SelfReplayDataModule(tmp_path / "dataset", LabelConfig(), LIMITS, (0.005, 10),
                                    batch_size=4, seed=0, frames=frames)
        data.setup()
        assert isinstance(data.train_set.images, np.memmap) is mapped
        assert data.val_set.images is data.train_set.images  # (one copy of the frames)


@pytest.mark.parametrize("mapped", [False, True])
def test_memory_grows_with_the_dataset_only_from_memory(tmp_path, mapped):
    """Peak memory (numpy's allocations, traced) of a load and one pass over the dataset:
    from memory it grows by the frames (one copy of them), mapped it stays under a few
    trajectories' worth."""
    peaks = []
    for trajectories in (10, 40):
        store = TrajectoryStore(tmp_path / f"{mapped}_{trajectories}")
        fill(store, trajectories, size=48)
        tracemalloc.start()
        data = FrameDataset(store.load(mapped=mapped), np.arange(trajectories * 20),
                            LabelConfig(), LIMITS, (0.005, 10), AUGMENT)
        for i in range(len(data)):
            data[i]
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    frame_bytes = 48 * 48 * 4
    if mapped:
        assert peaks[1] < 3 * 20 * frame_bytes + peaks[0]
        assert peaks[1] < 1.3 * peaks[0]
    else:  # one copy of the frames, no more
        assert 30 * 20 * frame_bytes < peaks[1] - peaks[0] < 1.3 * 30 * 20 * frame_bytes


def test_a_trajectory_of_another_image_size_is_refused_by_a_mapped_load(tmp_path):
    store = TrajectoryStore(tmp_path)
    fill(store, 2)
    rng = np.random.default_rng(0)
    store.write(0, 9, rng.integers(0, 256, (5, 16, 16, 3), dtype=np.uint8), np.zeros((5, 4)),
                np.zeros(4), np.zeros((5, 16, 16), np.uint8))
    with pytest.raises(DatasetError, match="traj_00009.npz: images"):
        store.load(mapped=True)


def test_the_smoke_main_job_trains_the_same_networks_from_mapped_frames(tmp_path):
    """The active collector's rounds and the final fit (keypoint figures included) read the
    mapped copy, and every weight comes out as from memory."""
    import torch

    from conftest import run_srlab

    weights = {}
    for frames in ("memory", "mapped"):
        run = tmp_path / frames
        result = run_srlab("budget=smoke", "logger=none", "eval.videos=0",
                           f"trainer.frames={frames}", f"hydra.run.dir={run}")
        assert result.returncode == 0, result.stderr[-2000:]
        assert (run / "dataset" / MAPPED_DIR).is_dir() is (frames == "mapped")
        weights[frames] = torch.load(run / "policy.ckpt", weights_only=False)["state_dict"]
    assert weights["memory"].keys() == weights["mapped"].keys()
    for key, value in weights["memory"].items():
        assert torch.equal(value, weights["mapped"][key]), key
