"""Labels from poses, the other-object shuffle, and the controller's decision rule."""

import numpy as np

from srlab.config import LabelConfig
from srlab.controller import SelfReplayController
from srlab.datamodule import FrameDataset, shuffle_others
from srlab.dataset import Frames
from srlab.labels import reach_action, reach_velocity, reached, relative_bottleneck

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


def test_the_stage_network_sees_frames_unaugmented():
    n = 6
    images = np.full((n, 64, 64, 3), 100, np.uint8)
    images[:, 5:15, 5:15] = 200
    segments = np.zeros((n, 64, 64), np.uint8)
    segments[:, 5:15, 5:15] = 1
    poses = np.zeros((n, 4))
    frames = Frames(images, segments, poses, poses + [0.01, 0, 0, 0], np.zeros(n, np.int64),
                    np.arange(n))
    data = FrameDataset(frames, np.arange(n), LabelConfig(), LIMITS, (0.005, 10), augment_prob=1.0)
    items = [data[i] for i in range(n)]
    assert any((item["image"].numpy() != images[0]).any() for item in items)
    for item in items:
        np.testing.assert_array_equal(item["stage_image"].numpy(), images[0])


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

