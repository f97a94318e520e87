"""Self-Replay as a method: its controller takes the scalings its networks were trained with."""

import numpy as np

from srlab.learning.learner import SelfReplayModule
from srlab.learning.labels import velocity_limits
from srlab.methods.self_replay import make_controller

from conftest import typed_config


class _Demo:
    num_stages = 1
    interaction_actions = [np.zeros((3, 5))]
    bottleneck_poses = np.zeros((1, 4))


def test_the_controller_scales_by_the_checkpoints_limits_not_the_configs():
    cfg = typed_config("task=cup")
    trained = SelfReplayModule(num_stages=1, keypoints=4, hidden=(8,), image_size=32,
                               limits=(0.05, 0.05, 0.05, 0.4), gains=(3.0, 4.0))
    controller = make_controller(cfg, trained, _Demo())
    np.testing.assert_allclose(controller.limits, [0.05, 0.05, 0.05, 0.4])
    assert controller.gain_linear == 3.0
    # Networks that record no scalings: the config's.
    plain = make_controller(cfg, object(), _Demo())
    np.testing.assert_allclose(plain.limits, velocity_limits(cfg.robot.max_linear_speed,
                                                             cfg.robot.max_yaw_rate))
    assert plain.gain_linear == cfg.labels.gain_linear
