"""Labels from poses, the other-object shuffle, the train/validation split, and the
controller's decision rule."""

import numpy as np
import pytest

from srlab.methods.self_replay import make_controller
from srlab.config import REPLAY_AGREE, LabelConfig
from srlab.data.dataset import FIXED_GROUP, DatasetError, Frames, TrajectoryStore, pack_segments
from srlab.evaluation.policy import Observation
from srlab.methods.controller import SelfReplayController
from srlab.learning.augment import (Augmentation, jitter_colours, paste_distractors,
                                   paste_shaded_distractors, shuffle_groups, shuffle_others)
from srlab.learning.datamodule import FrameDataset, SelfReplayDataModule
from srlab.learning.labels import reach_action, reach_velocity, reached, relative_bottleneck

from conftest import typed_config

LIMITS = np.array([0.1, 0.1, 0.1, 0.8])


def test_reach_label_points_at_the_bottleneck_in_the_gripper_frame():
    pose = np.array([[0.1, 0.0, 0.2, np.pi / 2]])  # gripper turned to face +y
    bottleneck = np.array([[0.1, 0.01, 0.2, np.pi / 2]])  # 1 cm along world +y: gripper +x
    rel = relative_bottleneck(pose, bottleneck)
    np.testing.assert_allclose(rel[0], [0.01, 0, 0, 0], atol=1e-12)
    v = reach_velocity(rel, LabelConfig(), LIMITS)[0]
    assert v[0] > 0 and abs(v[1]) < 1e-12


def test_reach_label_is_clipped_by_norm_and_keeps_its_direction():
    rel = np.array([[0.3, 0.4, 0.0, 2.0]])
    a = reach_action(rel, LabelConfig(), LIMITS)[0]
    assert np.linalg.norm(a[:3]) <= 1 + 1e-9 and a[3] == 1.0
    np.testing.assert_allclose(a[:2] / np.linalg.norm(a[:2]), [0.6, 0.8])


def test_reached_uses_both_tolerances():
    rel = np.array([[0.003, 0, 0, 0], [0.006, 0, 0, 0], [0.0, 0, 0, np.radians(20)]])
    assert reached(rel, 0.005, 10).tolist() == [True, False, False]


def test_shuffle_others_moves_only_the_other_objects():
    rng = np.random.default_rng(0)
    image = np.full((64, 64, 3), 100, np.uint8)
    segments = np.zeros((64, 64), np.uint8)
    image[5:15, 5:15] = 200  # another object
    segments[5:15, 5:15] = 1
    image[30:40, 30:40] = 50  # the reference object
    segments[30:40, 30:40] = 2
    outs = [shuffle_others(image, segments, rng) for _ in range(20)]
    for out in outs:
        np.testing.assert_array_equal(out[30:40, 30:40], 50)  # never painted over
    assert any((out[5:15, 5:15] == 100).all() for out in outs)  # erased
    assert any(((out == 200).all(-1) & (segments == 0)).any() for out in outs)  # pasted elsewhere


def _frame_dataset(images, segments, augment):
    """A FrameDataset of stage-0 frames 1 cm from their bottleneck."""
    n = len(images)
    poses = np.zeros((n, 4))
    frames = Frames(images, segments, poses, poses + [0.01, 0, 0, 0], np.zeros(n, np.int64),
                    np.arange(n))
    return FrameDataset(frames, np.arange(n), LabelConfig(), LIMITS, (0.005, 10), augment=augment)


def test_the_stage_network_sees_the_other_objects_where_they_are():
    n = 6
    images = np.full((n, 64, 64, 3), 100, np.uint8)
    images[:, 5:15, 5:15] = 200
    segments = np.zeros((n, 64, 64), np.uint8)
    segments[:, 5:15, 5:15] = 1
    data = _frame_dataset(images, segments, Augmentation(shuffle_others=1.0))
    items = [data[i] for i in range(n)]
    assert any((item["image"].numpy() != images[0]).any() for item in items)
    for item in items:
        np.testing.assert_array_equal(item["stage_image"].numpy(), images[0])


@pytest.mark.parametrize("paste, longest", [(paste_distractors, 15), (paste_shaded_distractors, 25)])
def test_pasted_distractors_cover_only_the_table(paste, longest):
    rng = np.random.default_rng(0)
    image = np.full((64, 64, 3), 100, np.uint8)
    segments = np.zeros((64, 64), np.uint8)
    image[20:44, 20:44] = 50  # an object, or the gripper
    segments[20:44, 20:44] = 2
    outs = [paste(image, segments, rng) for _ in range(30)]
    for out in outs:
        # The object and the ring of table pixels around it, its blended edge when anti-aliased.
        np.testing.assert_array_equal(out[20:44, 20:44], 50)
        np.testing.assert_array_equal(out[19:45, 19], 100)
        np.testing.assert_array_equal(out[19, 19:45], 100)
        np.testing.assert_array_equal(out[19:45, 44], 100)
        np.testing.assert_array_equal(out[44, 19:45], 100)
    changed = [(out != image).any(-1) for out in outs]
    assert all(c.any() for c in changed)  # at least one shape, every time
    # 1 to 4 shapes, none longer than ``longest`` pixels: never most of the table.
    assert max(c.sum() for c in changed) <= 4 * longest * longest
    colours = {tuple(out[c][0]) for out, c in zip(outs, changed)}
    assert len(colours) > 20  # any colour, not a fixed palette


def test_shaded_distractors_are_lit_from_one_side():
    rng = np.random.default_rng(3)
    image = np.full((64, 64, 3), 100, np.uint8)
    segments = np.zeros((64, 64), np.uint8)
    spreads = []
    for _ in range(40):
        out = paste_shaded_distractors(image, segments, rng).astype(int)
        changed = (out != 100).any(-1)
        brightness = out[changed].max(-1)
        spreads.append(brightness.max() - brightness.min())
    # A flat shape is one colour; most shaded ones span a range of brightness.
    assert np.median(spreads) > 20
    np.testing.assert_array_equal(paste_shaded_distractors(image, segments, np.random.default_rng(5)),
                                  paste_shaded_distractors(image, segments, np.random.default_rng(5)))


def test_colour_jitter_changes_brightness_within_its_amount():
    rng = np.random.default_rng(1)
    image = np.full((64, 64, 3), 120, np.uint8)
    means = []
    for _ in range(50):
        out = jitter_colours(image, 0.3, rng).astype(float)
        # Brightness by up to 30 %, a channel by up to a further 10 %, times a ramp of up to
        # 30 % of the distance from the centre in image widths (0.71 at a corner).
        ramp = 0.3 * np.sqrt(0.5)
        assert 120 * 0.6 * (1 - ramp) - 1 <= out.min() and out.max() <= 120 * 1.4 * (1 + ramp) + 1
        means.append(out.mean())
    assert np.std(means) > 5 and abs(np.mean(means) - 120) < 10
    np.testing.assert_array_equal(jitter_colours(image, 0.0, rng), image)


def test_jitter_and_distractors_reach_both_images_and_validation_stays_clean(tmp_path):
    n = 8
    images = np.full((n, 64, 64, 3), 100, np.uint8)
    segments = np.zeros((n, 64, 64), np.uint8)
    poses = np.zeros((n, 4))
    frames = Frames(images, segments, poses, poses + [0.01, 0, 0, 0], np.zeros(n, np.int64),
                    np.arange(n))
    augment = Augmentation(colour_jitter=0.3, distractors=1.0)
    data = FrameDataset(frames, np.arange(n), LabelConfig(), LIMITS, (0.005, 10), augment=augment)
    for i in range(n):
        item = data[i]
        # No other objects to shuffle here: the stage net sees what the reaching nets see.
        np.testing.assert_array_equal(item["image"].numpy(), item["stage_image"].numpy())
        assert (item["image"].numpy() != images[i]).any()
        np.testing.assert_array_equal(data[i]["image"].numpy(), item["image"].numpy())  # seeded
    store = TrajectoryStore(tmp_path / "dataset")
    for k in range(10):
        store.write(0, k, images[:2], poses[:2], np.array([0.01, 0, 0, 0]), segments[:2])
    module = SelfReplayDataModule(tmp_path / "dataset", LabelConfig(), LIMITS, (0.005, 10),
                                  batch_size=4, seed=0, val_fraction=0.2, augment=augment)
    module.setup()
    assert module.train_set.augment == augment and not module.val_set.augment


def test_network_augmentation_keys_reach_training():
    cfg = typed_config("network.colour_jitter=0.2", "network.distractors=0.5",
                       "network.shuffle_others=0.3")
    assert Augmentation.of(cfg.network) == Augmentation(0.3, 0.2, 0.5)
    cfg = typed_config("network.stage_shuffle=0.7")
    assert Augmentation.of(cfg.network).stage_shuffle == 0.7
    cfg = typed_config("network.distractor_style=shaded")
    assert Augmentation.of(cfg.network).distractor_style == "shaded"
    with pytest.raises(ValueError, match="network.distractor_style"):
        typed_config("network.distractor_style=round")


def _two_groups_and_the_gripper():
    """A 64x64 frame: group 1 (a 'block in its zone', two colours), group 2, the gripper."""
    image = np.full((64, 64, 3), 100, np.uint8)
    classes, groups = np.zeros((64, 64), np.uint8), np.zeros((64, 64), np.uint8)
    image[4:16, 4:16], groups[4:16, 4:16] = 180, 1  # the zone...
    image[8:12, 8:12], groups[8:12, 8:12] = 30, 1  # ...and the block in it
    image[40:48, 10:18], groups[40:48, 10:18] = 220, 2
    image[30:64, 40:64], groups[30:64, 40:64] = 0, 3  # the gripper
    classes[groups > 0] = 1
    classes[groups == 3] = 2
    return image, pack_segments(classes, groups, 2)


def _where(image, value):
    ys, xs = np.nonzero((image == value).all(-1))
    return (ys.min(), xs.min(), ys.max() - ys.min(), xs.max() - xs.min()) if len(ys) else None


def test_shuffle_groups_moves_each_group_whole_and_on_its_own():
    image, segments = _two_groups_and_the_gripper()
    rng = np.random.default_rng(0)
    offsets = []
    for _ in range(40):
        out = shuffle_groups(image, segments, rng)
        np.testing.assert_array_equal(out[30:, 40:], 0)  # the gripper never moves
        block, other = _where(out, 30), _where(out, 220)
        if block is None or other is None or block[2:] != (3, 3) or other[2:] != (7, 7):
            continue  # moved partly out of view or behind the gripper
        zone = (out[max(block[0] - 4, 0):block[0] + 8, max(block[1] - 4, 0):block[1] + 8] == 180)
        assert zone.all(-1).sum() > 0  # the block stays in its zone
        offsets.append((other[0] - block[0], other[1] - block[1]))
    assert len(set(offsets)) > 5  # the groups stand anywhere relative to each other
    assert (32, 2) in offsets  # ...and half the time where they were


def test_stage_shuffle_reaches_the_stage_image_only_and_needs_object_groups():
    image, segments = _two_groups_and_the_gripper()
    n = 6
    images, segs = np.repeat(image[None], n, 0), np.repeat(segments[None], n, 0)
    data = _frame_dataset(images, segs, Augmentation(stage_shuffle=1.0))
    items = [data[i] for i in range(n)]
    assert any((item["stage_image"].numpy() != image).any() for item in items)
    for item in items:
        np.testing.assert_array_equal(item["image"].numpy(), image)
    with pytest.raises(DatasetError, match="network.stage_shuffle"):
        _frame_dataset(images, segs & 3, Augmentation(stage_shuffle=1.0))  # no groups recorded
    assert FIXED_GROUP == 63


def test_train_and_validation_split_by_trajectory_never_by_frame(tmp_path):
    """Frames of one return are nearly the same image; split by frame, validation would
    score frames the networks trained on next to."""
    store = TrajectoryStore(tmp_path / "dataset")
    rng = np.random.default_rng(0)
    lengths = {}
    for stage in range(2):
        for k in range(10):
            t = len(lengths)  # every pixel of a frame holds its trajectory's number
            n = int(rng.integers(3, 12))
            lengths[t] = n
            poses = np.zeros((n, 4))
            poses[:, 0] = np.linspace(0.1, 0.0, n)
            store.write(stage, k, np.full((n, 8, 8, 3), t, np.uint8), poses, np.zeros(4),
                        np.zeros((n, 8, 8), np.uint8))
    data = SelfReplayDataModule(tmp_path / "dataset", LabelConfig(), LIMITS, (0.005, 10),
                                batch_size=4, seed=0, val_fraction=0.3)
    data.setup()
    train = np.array([data.train_set.frame(i)[0][0, 0, 0] for i in range(len(data.train_set))])
    val = np.array([data.val_set.frame(i)[0][0, 0, 0] for i in range(len(data.val_set))])
    assert set(train).isdisjoint(val)
    assert len(set(val)) == 6 and len(set(train)) == 14  # 30% of 20 trajectories
    for t in range(len(lengths)):  # each trajectory whole on its side
        assert (train == t).sum() + (val == t).sum() == lengths[t]
        assert (train == t).sum() in (0, lengths[t])


class _Policy:
    def __init__(self, stage_probs, action, reached_prob):
        self.out = {"stage_probs": np.array([stage_probs]), "action": np.array([action]),
                    "reached_prob": np.array([reached_prob])}

    def predict(self, image):
        return self.out


class _Demo:
    interaction_actions = [np.array([[0, 0, 0, 0, 0.0]]), np.array([[0, 0, 0, 0, 1.0]])]


def test_controller_picks_the_stage_and_needs_both_heads_to_agree():
    slow = [[0.0] * 4, [0.1, 0, 0, 0]]  # stage 1 policy: 1 cm/s, i.e. 2 mm at gain 5
    fast = [[0.0] * 4, [1.0, 0, 0, 0]]  # stage 1 policy: full speed, far away
    image = np.zeros((64, 64, 3), np.uint8)
    agree = SelfReplayController(_Policy([0.2, 0.8], slow, [0.1, 0.9]), _Demo(), LIMITS,
                                 0.5, agreement_distance=0.01, gain_linear=5.0).decide(image)
    assert agree.stage == 1 and agree.reached and agree.grip == 1.0
    disagree = SelfReplayController(_Policy([0.2, 0.8], fast, [0.1, 0.9]), _Demo(), LIMITS,
                                    0.5, agreement_distance=0.01, gain_linear=5.0).decide(image)
    assert not disagree.reached
    np.testing.assert_allclose(disagree.velocity, [0.1, 0, 0, 0])


def test_reached_frames_fire_only_after_that_many_reached_steps_running():
    slow = [[0.0] * 4, [0.1, 0, 0, 0]]
    image = np.zeros((64, 64, 3), np.uint8)
    policy = _Policy([0.2, 0.8], slow, [0.1, 0.9])
    controller = SelfReplayController(policy, _Demo(), LIMITS, 0.5, gain_linear=5.0,
                                      reached_frames=3)
    assert [controller.decide(image).reached for _ in range(4)] == [False, False, True, True]
    controller.replayed(1)  # a replay starts the count again
    assert not controller.decide(image).reached
    controller.reset()
    never = _Policy([0.2, 0.8], slow, [0.1, 0.2])
    controller.policy = never  # one step that says "not there" breaks the streak
    assert not controller.decide(image).reached
    controller.policy = policy
    assert [controller.decide(image).reached for _ in range(3)] == [False, False, True]


def test_stage_gate_allows_no_stage_beyond_the_next_unreplayed_one():
    action = [[0.0] * 4, [0.0] * 4]
    image = np.zeros((64, 64, 3), np.uint8)
    policy = _Policy([0.2, 0.8], action, [0.0, 0.0])
    gated = SelfReplayController(policy, _Demo(), LIMITS, 0.5, stage_gate=True)
    assert gated.decide(image).stage == 0  # nothing replayed yet: stage 1 cannot be
    gated.replayed(0)
    assert gated.decide(image).stage == 1
    policy.out["stage_probs"] = np.array([[0.9, 0.1]])
    assert gated.decide(image).stage == 0  # back a stage (a dropped object) stays free
    gated.reset()
    policy.out["stage_probs"] = np.array([[0.2, 0.8]])
    assert gated.decide(image).stage == 0
    ungated = SelfReplayController(policy, _Demo(), LIMITS, 0.5)
    assert ungated.decide(image).stage == 1


def test_stage_memory_goes_back_only_after_enough_steps_naming_an_earlier_stage():
    image = np.zeros((64, 64, 3), np.uint8)
    policy = _Policy([0.9, 0.1], [[0.0] * 4, [0.0] * 4], [0.0, 0.0])
    controller = SelfReplayController(policy, _Demo(), LIMITS, 0.5, stage_gate=True,
                                      back_steps=3)
    assert controller.decide(image).stage == 0  # nothing replayed: stage 0 as the net says
    controller.replayed(0)
    assert [controller.decide(image).stage for _ in range(4)] == [1, 1, 0, 0]
    controller.replayed(0)
    policy.out["stage_probs"] = np.array([[0.9, 0.1]])
    assert [controller.decide(image).stage for _ in range(2)] == [1, 1]
    policy.out["stage_probs"] = np.array([[0.2, 0.8]])  # one step of stage 1 breaks the run
    assert controller.decide(image).stage == 1
    policy.out["stage_probs"] = np.array([[0.9, 0.1]])
    assert [controller.decide(image).stage for _ in range(3)] == [1, 1, 0]
    controller.reset()
    assert controller.decide(image).stage == 0
    with pytest.raises(ValueError, match="back_steps"):
        SelfReplayController(policy, _Demo(), LIMITS, 0.5, back_steps=0)


def test_replay_agree_keeps_a_stage_only_the_memory_holds_from_replaying():
    """After stage 0's replay the memory holds stage 1; the net names stage 0 (a dropped
    object) while r_1 says reached: "none" replays stage 1, "hold" waits under pi_1 until the
    memory goes back, "back" goes back to stage 0 at once."""
    image = np.zeros((64, 64, 3), np.uint8)
    policy = _Policy([0.9, 0.1], [[0.0] * 4, [0.0] * 4], [0.0, 0.9])
    decisions = {}
    for mode in REPLAY_AGREE:
        controller = SelfReplayController(policy, _Demo(), LIMITS, 0.5, stage_gate=True,
                                          back_steps=3, replay_agree=mode)
        controller.replayed(0)
        decisions[mode] = [(d.stage, d.reached) for d in (controller.decide(image)
                                                          for _ in range(4))]
    assert decisions["none"][0] == (1, True)  # the memory's stage is replayed, empty-handed
    assert decisions["hold"] == [(1, False), (1, False), (0, False), (0, False)]
    assert decisions["back"] == [(1, False), (0, False), (0, False), (0, False)]
    assert decisions["held"] == decisions["back"]  # a demo without ``held``: as "back"
    for entered, expect in ((["", "cup"], decisions["back"]), (["", ""], decisions["none"])):
        demo = _Demo()
        demo.held = entered  # "held": as "back" only in a stage entered holding an object
        controller = SelfReplayController(policy, demo, LIMITS, 0.5, stage_gate=True,
                                          back_steps=3, replay_agree="held")
        controller.replayed(0)
        assert [(d.stage, d.reached) for d in (controller.decide(image)
                                               for _ in range(4))] == expect
    agreeing = _Policy([0.1, 0.9], [[0.0] * 4, [0.0] * 4], [0.0, 0.9])  # the net names 1 too
    controller = SelfReplayController(agreeing, _Demo(), LIMITS, 0.5, stage_gate=True,
                                      back_steps=3, replay_agree="back")
    controller.replayed(0)
    assert controller.decide(image).reached
    with pytest.raises(ValueError, match="replay_agree"):
        SelfReplayController(policy, _Demo(), LIMITS, 0.5, replay_agree="sometimes")
    assert _controller(policy).replay_agree == "held"  # the default
    with pytest.raises(ValueError, match="network.replay_agree"):
        typed_config("task=cup", "network.replay_agree=sometimes")


def test_grasp_check_keeps_a_stage_entered_holding_out_while_the_hand_is_empty():
    """The demo entered stage 1 holding the cup; the net names stage 1 throughout."""
    image, pose = np.zeros((64, 64, 3), np.uint8), np.zeros(4)
    policy = _Policy([0.1, 0.9], [[0.0] * 4, [0.0] * 4], [0.0, 0.0])
    demo = _Demo()
    demo.held = ["", "cup"]
    controller = SelfReplayController(policy, demo, LIMITS, 0.5, stage_gate=True,
                                      back_steps=100, grasp_check=0.002)
    controller.replayed(0)

    def stage(fingers, closed):
        controller.sense(Observation(wrist=image, pose=pose, step=0, fingers=fingers,
                                     closed=closed))
        return controller.decide(image).stage

    assert stage(0.012, True) == 1  # closed on the cup
    assert stage(0.0, True) == 0  # closed on nothing: dropped, back at once
    assert stage(0.04, False) == 0  # open: nothing held (the grasp again)
    controller.replayed(0)
    assert stage(0.012, True) == 1
    assert stage(None, None) == 1  # nothing sensed: the image alone
    off = SelfReplayController(policy, demo, LIMITS, 0.5, stage_gate=True, back_steps=100)
    off.replayed(0)
    off.sense(Observation(wrist=image, pose=pose, step=0, fingers=0.0, closed=True))
    assert off.decide(image).stage == 1  # off: the image alone
    assert _controller(policy).grasp_check == 0.002  # the default: 2 mm per finger
    assert _controller(policy, "network.grasp_check_mm=0").holds is None


# -- the controller as a run's config builds it (srlab.methods.self_replay.make_controller) ---------------------
# The paper's controller, one frame, the image alone: what these tests vary one key of.
PAPER_CONTROLLER = ("head=velocity", "network.height=learned", "network.reached_frames=1",
                    "network.yaw_prior=none")


def _controller(policy, *overrides):
    return make_controller(typed_config("task=cup", *PAPER_CONTROLLER, *overrides), policy, _Demo())


def test_the_default_controller_settings_reach_the_controller():
    """Defaults: the demo's heights, 3 frames running, r_j's threshold from the head."""
    controller = make_controller(typed_config("task=cup"), _HeightPolicy(), _Demo())
    assert (controller.height, controller.reached_frames, controller.threshold) == ("demo", 3, 0.9)
    velocity = make_controller(typed_config("task=cup", "head=velocity"), _HeightPolicy(), _Demo())
    assert velocity.threshold == 0.5
    chosen = make_controller(typed_config("task=cup", "network.reached_threshold=0.7"),
                             _HeightPolicy(), _Demo())
    assert chosen.threshold == 0.7


def test_stage_gate_from_the_config_reaches_the_controller():
    image = np.zeros((64, 64, 3), np.uint8)
    later = _Policy([0.2, 0.8], [[0.0] * 4, [0.0] * 4], [0.0, 0.0])  # favours stage 1
    assert _controller(later).decide(image).stage == 0  # network.stage_gate defaults on
    assert _controller(later, "network.stage_gate=true").decide(image).stage == 0
    assert _controller(later, "network.stage_gate=false").decide(image).stage == 1
    assert _controller(later).back_steps == 100  # the default: 5 s at 20 Hz
    assert _controller(later, "network.stage_back_steps=1").back_steps == 1  # the paper's
    with pytest.raises(ValueError, match="network.stage_back_steps"):
        typed_config("task=cup", "network.stage_back_steps=0")


def test_reached_agreement_and_threshold_from_the_config_reach_the_controller():
    image = np.zeros((64, 64, 3), np.uint8)
    # r_0 says "there" (0.9); pi_0's command says how far: at full speed at least 2 cm
    # (0.1 m/s over gain 5), at 0.1 of it 2 mm. cup's reached_position is 6 mm.
    far = _Policy([1.0, 0.0], [[1.0, 0, 0, 0], [0.0] * 4], [0.9, 0.0])
    near = _Policy([1.0, 0.0], [[0.1, 0, 0, 0], [0.0] * 4], [0.9, 0.0])
    # Default agreement 2 x 6 mm = 12 mm: the near one fires, the far one does not.
    assert _controller(near).decide(image).reached
    assert not _controller(far).decide(image).reached
    # 0: the classifier alone decides, as in the paper.
    assert _controller(far, "network.reached_agreement=0").decide(image).reached
    # 0.25 x 6 mm = 1.5 mm: closer than the near one's 2 mm.
    assert not _controller(near, "network.reached_agreement=0.25").decide(image).reached
    # The agreement distance is read against the label gain: at gain 10, 1 mm.
    assert _controller(near, "network.reached_agreement=0.25",
                       "labels.gain_linear=10").decide(image).reached
    # And the classifier's own threshold.
    assert not _controller(near, "network.reached_threshold=0.95").decide(image).reached


class _HeightPolicy:
    """Records the dz it is given."""

    def __init__(self):
        self.dz = "never called"

    def predict(self, image, dz=None):
        self.dz = dz
        return {"stage_probs": np.array([[1.0, 0.0]]), "action": np.zeros((1, 2, 4)),
                "reached_prob": np.zeros((1, 2))}


def test_height_from_the_demo_gives_each_stage_its_bottleneck_height_above_the_gripper():
    demo = _Demo()
    demo.bottleneck_poses = np.array([[0.1, 0.0, 0.05, 0.0], [0.2, 0.1, 0.08, 0.3]])
    policy = _HeightPolicy()
    learned = SelfReplayController(policy, demo, LIMITS)
    learned.decide(np.zeros((8, 8, 3), np.uint8), height=0.07)
    assert policy.dz is None  # the paper's controller: the image alone
    from_demo = SelfReplayController(policy, demo, LIMITS, height="demo")
    from_demo.decide(np.zeros((8, 8, 3), np.uint8), height=0.07)
    np.testing.assert_allclose(policy.dz, [-0.02, 0.01])
    with pytest.raises(ValueError, match="height"):
        from_demo.decide(np.zeros((8, 8, 3), np.uint8))
    with pytest.raises(ValueError, match="height"):
        SelfReplayController(policy, demo, LIMITS, height="lidar")
