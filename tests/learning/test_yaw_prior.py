"""The yaw prior (``network.yaw_prior``): where each stage's bottleneck yaw is expected in the
world, the half turn chosen nearer it, and turning to it first (srlab/methods/controller.py,
the pose head's ``with_yaw_prior``)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from conftest import typed_config
from srlab.app import config_dict, eval_settings
from srlab.learning.heads import PoseHead, VelocityHead
from srlab.methods.controller import SelfReplayController, expected_yaws
from srlab.methods.self_replay import make_controller

LIMITS = (0.1, 0.1, 0.1, 1.0)
GAINS = (5.0, 4.0)
TOLERANCE = (0.002, 3.0)  # m, deg


def _head_out(head, yaw_deg):
    """A pose head's outputs for one frame and two stages whose poses are 0 but for yaw."""
    pose = torch.zeros(1, 2, 4)
    pose[0, :, 3] = torch.tensor(np.radians(yaw_deg), dtype=torch.float32)
    return head._with_pose({}, pose)


def test_the_pose_head_uses_the_expected_yaw_until_trusted_and_may_turn_an_estimate_round():
    head = PoseHead(LIMITS, GAINS, TOLERANCE)
    out = _head_out(head, [-80.0, 100.0])
    centre = torch.tensor(np.radians([[60.0, 60.0]]), dtype=torch.float32)
    both = torch.tensor([[True, True]])
    # half_turn: -80 is 140 from 60, its half turn 100 is 40 from it; 100 is kept.
    turned = head.with_yaw_prior(out, centre, both, half_turn=True)
    np.testing.assert_allclose(_yaws(turned), [100.0, 100.0], atol=1e-4)
    np.testing.assert_allclose(turned["action"][0, 0], turned["action"][0, 1])
    assert turned["action"][0, 0, 3] > 0 and out["action"][0, 0, 3] < 0
    np.testing.assert_allclose(_yaws(head.with_yaw_prior(out, centre, both, half_turn=False)),
                               [-80.0, 100.0], atol=1e-4)
    # Not trusted: the expected yaw itself, and the reached test follows it.
    first = head.with_yaw_prior(out, centre, torch.tensor([[False, True]]), half_turn=False)
    np.testing.assert_allclose(_yaws(first), [60.0, 100.0], atol=1e-4)
    at_bottleneck = _head_out(head, [0.0, 0.0])
    assert (at_bottleneck["reached_logits"] > 0).all()
    held = head.with_yaw_prior(at_bottleneck, centre, torch.tensor([[False, True]]), False)
    assert held["reached_logits"][0, 0] < 0 and held["reached_logits"][0, 1] > 0


def _yaws(out):
    return np.degrees(out["relative_pose"][0, :, 3].numpy())


def test_a_velocity_head_turns_to_the_expected_yaw_first_but_cannot_turn_an_estimate_round():
    head = VelocityHead(LIMITS, GAINS, TOLERANCE)
    out = {"action": torch.full((1, 2, 4), 0.5), "reached_logits": torch.ones(1, 2)}
    centre = torch.tensor(np.radians([[10.0, 10.0]]), dtype=torch.float32)
    first = head.with_yaw_prior(out, centre, torch.tensor([[False, True]]), half_turn=False)
    # stage 0: yaw at the labels' gain towards 10 degrees (4 x 0.17 rad/s of 1), never fired
    assert math.isclose(float(first["action"][0, 0, 3]), 4.0 * math.radians(10), rel_tol=1e-5)
    assert first["reached_logits"][0, 0] == -math.inf and first["reached_logits"][0, 1] == 1.0
    assert torch.equal(first["action"][0, 1], out["action"][0, 1])
    assert torch.equal(first["action"][0, 0, :3], out["action"][0, 0, :3])
    with pytest.raises(ValueError, match="half_turn needs a pose head"):
        head.with_yaw_prior(out, centre, torch.ones(1, 2, dtype=torch.bool), half_turn=True)
    with pytest.raises(Exception, match="network.yaw_prior"):
        typed_config("head=velocity", "network.yaw_prior=half_turn")
    assert typed_config("head=velocity").network.yaw_prior == "turn_first"


def _task(yaw_range_deg=120.0):
    stages = (SimpleNamespace(reference="peg"), SimpleNamespace(reference="hole"))
    return SimpleNamespace(stages=stages, cfg=SimpleNamespace(
        placement=SimpleNamespace(yaw_range_deg=yaw_range_deg)))


class _Demo:
    num_stages = 2
    interaction_actions = [np.zeros((1, 5)), np.ones((1, 5))]
    placement = {"peg": np.array([0.4, 0.1, 0.02, math.radians(20)]),
                 "hole": np.array([0.5, -0.1, 0.02, math.radians(-50)])}
    bottleneck_poses = np.array([[0.4, 0.1, 0.1, math.radians(110)],
                                 [0.5, -0.1, 0.1, math.radians(-30)]])


def test_expected_yaws_turn_each_reference_back_to_the_middle_of_the_placement():
    np.testing.assert_allclose(np.degrees(expected_yaws(_task(), _Demo())), [90.0, 20.0])
    with pytest.raises(ValueError, match="task.placement.yaw_range_deg=180"):
        expected_yaws(_task(180.0), _Demo())


class _Recorder:
    """A policy whose outputs are fixed; records the yaw prior it is given."""

    def __init__(self):
        self.priors = []

    def predict(self, image, dz=None, yaw_prior=None):
        self.priors.append(yaw_prior)
        return {"stage_probs": np.array([[0.9, 0.1]]), "action": np.zeros((1, 2, 4)),
                "reached_prob": np.zeros((1, 2))}


def test_turn_first_trusts_a_stage_once_the_gripper_turned_to_within_its_expected_yaw():
    policy, image = _Recorder(), np.zeros((64, 64, 3), np.uint8)
    centres = np.radians([90.0, 20.0])
    controller = SelfReplayController(policy, _Demo(), np.array(LIMITS), yaw_centres=centres,
                                      turn_first=True, within=math.radians(15))
    # Stage 0 all along. At 20 the gripper is at stage 1's expected yaw, which is not the
    # stage it is in; at 80 it is within 15 of stage 0's: trusted from the next step on.
    for yaw in (0.0, 20.0, 80.0, 60.0):
        controller.decide(image, yaw=math.radians(yaw))
    trusted = [prior[1].tolist() for prior in policy.priors]
    assert trusted == [[False, False], [False, False], [False, False], [True, False]]
    np.testing.assert_allclose(np.degrees(policy.priors[0][0]), [90.0, 20.0])
    np.testing.assert_allclose(np.degrees(policy.priors[1][0]), [70.0, 0.0], atol=1e-9)
    assert not any(prior[2] for prior in policy.priors)  # (no half_turn asked for)
    controller.reset()
    controller.decide(image, yaw=0.0)
    assert policy.priors[-1][1].tolist() == [False, False]
    with pytest.raises(ValueError, match="the gripper's yaw"):
        controller.decide(image)


def test_half_turn_alone_trusts_every_stage_from_the_start():
    policy, image = _Recorder(), np.zeros((64, 64, 3), np.uint8)
    controller = SelfReplayController(policy, _Demo(), np.array(LIMITS),
                                      yaw_centres=np.radians([90.0, 20.0]), half_turn=True)
    controller.decide(image, yaw=0.0)
    assert policy.priors[0][1].tolist() == [True, True] and policy.priors[0][2]


def test_the_yaw_prior_from_the_config_reaches_the_controller():
    cfg = typed_config("task=cup", "network.yaw_prior=turn_first",
                       "network.yaw_prior_within_deg=10")
    controller = make_controller(cfg, _Recorder(), _Demo(), np.radians([90.0, 20.0]))
    assert controller.turn_first and not controller.half_turn
    assert math.isclose(controller.within, math.radians(10))
    both = make_controller(typed_config("task=cup", "network.yaw_prior=turn_first+half_turn"),
                           _Recorder(), _Demo(), np.radians([90.0, 20.0]))
    assert both.turn_first and both.half_turn
    plain = make_controller(typed_config("task=cup"), _Recorder(), _Demo())
    assert plain.yaw_centres is None  # (the method passes the centres: SelfReplay.policy)
    assert typed_config("task=cup").network.yaw_prior == "turn_first"  # the default
    with pytest.raises(Exception, match="network.yaw_prior"):
        typed_config("network.yaw_prior=sideways")


def test_an_evaluation_records_the_prior_against_what_the_run_itself_did():
    cfg = typed_config("task=cup")  # the default: turn_first
    made_with_none = {"config": config_dict(typed_config("task=cup", "network.yaw_prior=none"))}
    assert eval_settings(cfg, made_with_none)["controller"] == {"network.yaw_prior": "turn_first"}
    made_with_it = {"config": config_dict(cfg)}
    assert eval_settings(cfg, made_with_it)["controller"] == {}
    # A run made before the key existed had no prior: evaluated now, its record says so.
    before = {"config": config_dict(cfg)}
    del before["config"]["network"]["yaw_prior"]
    assert eval_settings(cfg, before)["controller"] == {"network.yaw_prior": "turn_first"}
