"""DSAE, heads and the Self-Replay training module, on synthetic frames made here."""

from __future__ import annotations

import lightning as L
import numpy as np
import pytest
import torch
import torch.nn.functional as F
from torch.utils.data import DataLoader, Dataset

from srlab.learning.keypoint_figure import keypoint_figure
from srlab.learning.learner import SelfReplayModule, reach_net, reached_net
from srlab.config import ConfigError, compose_config, validate
from srlab.learning.networks import (
    DSAE, MLPHead, SpatialSoftArgmax, frames_to_input, local_max, normalise_input,
)
from srlab.learning.train import build_module

# Lightning's advice to add DataLoader workers does not apply to in-memory tensors on 2 cores.
pytestmark = pytest.mark.filterwarnings("ignore:.*does not have many workers:UserWarning")


class FrameDataset(Dataset):
    """Indexes a dict of equal-length tensors into per-frame dicts, as the real dataset does."""

    def __init__(self, frames: dict[str, torch.Tensor]):
        self.frames = frames

    def __len__(self) -> int:
        return len(self.frames["stage"])

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        return {k: v[i] for k, v in self.frames.items()}


def square_frames(n: int, rng: np.random.Generator, size: int = 32, side: int = 6) -> dict:
    """A bright square at a random place on a dim noisy background, labelled like Self-Replay.

    ``action``: the square's offset from the image centre, normalised to [-1, 1], in (vx, vy);
    ``stage``: 0 if the square is in the left half, 1 if in the right;
    ``reached``: the square's centre within 2 px of the image centre on both axes.
    """
    images = rng.integers(0, 40, (n, size, size, 3), dtype=np.uint8)
    corners = rng.integers(0, size - side + 1, (n, 2))  # (col, row) of the top-left pixel
    for image, (col, row) in zip(images, corners):
        image[row:row + side, col:col + side] = (255, 220, 60)
    offset = (corners + side / 2 - size / 2) / (size / 2 - side / 2)
    centre_error = np.abs(corners + side / 2 - size / 2)
    return {
        "image": torch.from_numpy(images),
        "stage": torch.from_numpy((offset[:, 0] > 0).astype(np.int64)),
        "action": torch.from_numpy(
            np.concatenate([offset, np.zeros((n, 2))], axis=1).astype(np.float32)),
        "reached": torch.from_numpy((centre_error <= 2).all(axis=1).astype(np.float32)),
        "relative_pose": torch.zeros(n, 4),
    }


def random_batch(num_stages: int, stages: list[int], size: int = 64, seed: int = 0) -> dict:
    g = torch.Generator().manual_seed(seed)
    b = len(stages)
    return {
        "image": torch.randint(0, 256, (b, size, size, 3), dtype=torch.uint8, generator=g),
        "stage": torch.tensor(stages, dtype=torch.int64),
        "action": torch.rand(b, 4, generator=g) * 2 - 1,
        "reached": (torch.rand(b, generator=g) < 0.3).float(),
        "relative_pose": torch.zeros(b, 4),
    }


def quiet_trainer(**kwargs) -> L.Trainer:
    return L.Trainer(accelerator="cpu", devices=1, logger=False, enable_checkpointing=False,
                     enable_progress_bar=False, enable_model_summary=False, **kwargs)


# --- SpatialSoftArgmax -------------------------------------------------------------------------

def test_soft_argmax_finds_a_sharp_peak():
    h, w = 16, 64
    features = torch.zeros(2, 3, h, w)
    features[0, 0, 4, 3 * w // 4] = 50.0  # three quarters along the width, a quarter down
    features[0, 1, h - 1, 0] = 50.0  # bottom-left corner pixel
    features[1, 2, h // 2, w // 2] = 50.0
    keypoints = SpatialSoftArgmax(h, w)(features)
    assert keypoints.shape == (2, 3, 2)
    x, y = keypoints[0, 0]
    assert abs(x - 0.5) < 0.02 and abs(y + 0.5) < 0.07
    # Pixel centres: the corner pixel's centre is half a pixel inside the [-1, 1] square.
    torch.testing.assert_close(keypoints[0, 1], torch.tensor([-1 + 1 / w, 1 - 1 / h]))
    # A flat map has its mass spread evenly, so its expected location is the centre.
    torch.testing.assert_close(keypoints[0, 2], torch.zeros(2), atol=1e-6, rtol=0)


def test_soft_argmax_temperature_sharpens_and_learns():
    features = torch.zeros(1, 1, 8, 8)
    features[0, 0, 0, 7] = 2.0  # a weak peak in the top-right corner
    soft = SpatialSoftArgmax(8, 8, temperature=1.0, learnable=False)(features)
    sharp = SpatialSoftArgmax(8, 8, temperature=0.05, learnable=False)(features)
    assert sharp[0, 0, 0] > soft[0, 0, 0] and sharp[0, 0, 1] < soft[0, 0, 1]
    learnable = SpatialSoftArgmax(8, 8)
    learnable(features).sum().backward()
    assert learnable.log_temperature.grad is not None
    with pytest.raises(ValueError, match="built for 8x8"):
        learnable(torch.zeros(1, 1, 4, 4))


# --- DSAE and heads ----------------------------------------------------------------------------

def test_dsae_shapes_and_ranges():
    dsae = DSAE(keypoints=8, image_size=64, recon_size=32)
    images = torch.rand(3, 3, 64, 64)
    keypoints, reconstruction = dsae(images)
    assert keypoints.shape == (3, 8, 2) and reconstruction.shape == (3, 1, 32, 32)
    assert keypoints.abs().max() <= 1 and 0 <= reconstruction.min() <= reconstruction.max() <= 1
    grey = dsae.recon_target(torch.full((2, 3, 64, 64), 0.5))
    torch.testing.assert_close(grey, torch.full((2, 1, 32, 32), 0.5))


def test_mlp_head_shape():
    assert MLPHead(10, 3, hidden=(16, 16))(torch.zeros(5, 10)).shape == (5, 3)


# --- SelfReplayModule ----------------------------------------------------------------------------

@pytest.mark.parametrize("shared_encoder", [False, True])
def test_module_nets_and_output_shapes(shared_encoder):
    module = SelfReplayModule(num_stages=3, keypoints=8, shared_encoder=shared_encoder)
    assert len(module.encoders) == (1 if shared_encoder else 1 + 2 * 3)
    per_stage = {f(j) for j in range(3) for f in (reach_net, reached_net)}
    assert set(module.heads) == {"stage", *per_stage}
    images = module.images_to_input(random_batch(3, [0, 1, 2, 1])["image"])
    assert images.shape == (4, 3, 64, 64) and images.dtype == torch.float32
    out = module(images)
    assert out["stage_logits"].shape == (4, 3)
    assert out["action"].shape == (4, 3, 4) and out["action"].abs().max() <= 1
    assert out["reached_logits"].shape == (4, 3)
    losses = module.losses(random_batch(3, [0, 1, 2, 1]))
    assert set(losses) == {"loss", "stage_loss", "reach_loss", "reached_loss", "recon_loss"}
    assert all(torch.isfinite(v) and v.ndim == 0 for v in losses.values())


@pytest.mark.filterwarnings("ignore:You are trying to `self.log\\(\\)`:UserWarning")
@pytest.mark.parametrize("shared_encoder", [False, True])
def test_batch_without_a_stage_still_trains(shared_encoder):
    torch.manual_seed(0)
    module = SelfReplayModule(num_stages=3, keypoints=8, shared_encoder=shared_encoder)
    optimizer = module.optimizer()
    before = {name: p.detach().clone() for name, p in module.named_parameters()}
    loss = module.training_step(random_batch(3, [0, 2, 2, 0, 2]), 0)
    assert torch.isfinite(loss)
    loss.backward()
    optimizer.step()
    # Stage 1 has no frames: its heads (and, unshared, its DSAEs) get no gradient and stay put.
    for name in (reach_net(1), reached_net(1)):
        assert all(p.grad is None for p in module.heads[name].parameters())
        if not shared_encoder:
            assert all(p.grad is None for p in module.encoders[name].parameters())
    for name in (reach_net(0), reached_net(2), "stage"):
        assert all(p.grad is not None for p in module.heads[name].parameters())
    changed = {name for name, p in module.named_parameters() if not torch.equal(p, before[name])}
    assert any(name.startswith("heads.reach_0.") for name in changed)
    assert not any(name.startswith("heads.reach_1.") for name in changed)


def test_channel_mean_norm_divides_out_a_light_that_scales_each_channel():
    rng = np.random.default_rng(0)
    images = torch.from_numpy(rng.uniform(0.1, 0.6, (2, 3, 16, 16)).astype(np.float32))
    light = torch.tensor([1.5, 0.8, 1.2]).view(1, 3, 1, 1)
    normed = normalise_input(images, "channel_mean")
    assert torch.allclose(normed.mean(dim=(2, 3)), torch.full((2, 3), 0.4), atol=1e-5)
    assert torch.allclose(normalise_input(images * light, "channel_mean"), normed, atol=1e-5)
    assert normalise_input(images, "none") is images
    with pytest.raises(ValueError, match="input norm"):
        normalise_input(images, "whiten")


def test_chroma_norm_divides_out_each_pixels_shading_and_keeps_its_colour():
    rng = np.random.default_rng(0)
    images = torch.from_numpy(rng.uniform(0.2, 0.6, (2, 3, 16, 16)).astype(np.float32))
    shading = torch.from_numpy(rng.uniform(0.5, 1.5, (2, 1, 16, 16)).astype(np.float32))
    normed = normalise_input(images, "chroma")
    assert normed.shape == images.shape and float(normed.max()) == pytest.approx(1.0)
    assert torch.allclose(normed.amax(dim=1), torch.ones(2, 16, 16))
    assert torch.allclose(normalise_input(images * shading, "chroma"), normed, atol=0.02)
    tan, orange = torch.tensor([0.7, 0.58, 0.44]), torch.tensor([0.9, 0.5, 0.1])
    pair = torch.stack([tan, orange]).view(2, 3, 1, 1)
    assert (normalise_input(pair, "chroma")[0] - normalise_input(pair, "chroma")[1]).abs().max() > 0.3


@pytest.mark.parametrize("radius", [1, 2, 3, 4, 7])
def test_local_max_is_max_pool_over_the_square(radius):
    images = torch.rand(3, 2, 17, 23)
    expected = torch.nn.functional.max_pool2d(images, 2 * radius + 1, stride=1, padding=radius)
    assert torch.equal(local_max(images, radius), expected)


def test_chroma_luma_keeps_a_dark_patch_dark_against_its_surround_under_any_brightness():
    """A black square on a grey block: chroma makes the two one colour, chroma_luma keeps the
    square dark against the block, and a light made dimmer or brighter changes neither by
    more than the floor added to every channel does (0.04 here on the square)."""
    block = torch.full((1, 3, 16, 16), 0.5)
    block[..., 6:10, 6:10] = 0.05
    chroma, luma = normalise_input(block, "chroma"), normalise_input(block, "chroma_luma")
    assert torch.allclose(chroma[..., 8, 8], chroma[..., 0, 0], atol=1e-6)
    assert (luma[..., 8, 8] < 0.25 * luma[..., 0, 0]).all()
    for scale in (0.4, 1.8):
        lit = (block * scale).clamp(0, 1)
        assert torch.allclose(normalise_input(lit, "chroma_luma"), luma, atol=0.05)


@pytest.mark.parametrize("norm", ["chroma", "chroma_luma"])
def test_chroma_norm_holds_under_the_moved_light_of_a_rendered_scene(norm):
    """The moved light of eval.lighting changes a rendered frame by about a fifth of its range
    on average; after chroma the two frames differ by little against the frame's own spread."""
    from srlab.sim.build import make_robot, make_task
    from srlab.sim.perturb import lighting

    cfg = validate(compose_config(["task=cut"]))
    task = make_task(cfg.task)
    robot = make_robot(cfg.robot, task)
    try:
        robot.reset(task.sample_placement(np.random.default_rng(3)))
        lit = robot.observe()
        with lighting(robot.model, 200.0, 35.0, 1.6, 0.6):
            robot.forward()
            moved = robot.observe()
        robot.forward()
    finally:
        robot.close()
    a, b = (frames_to_input(x, torch.device("cpu")) for x in (lit, moved))
    assert (a - b).abs().mean() > 0.1
    ca, cb = normalise_input(a, norm), normalise_input(b, norm)
    spread = (ca - ca.mean(dim=(2, 3), keepdim=True)).abs().mean()
    assert (ca - cb).abs().mean() < 0.2 * spread


@pytest.mark.parametrize("norm", ["none", "channel_mean", "chroma", "chroma_luma"])
def test_network_input_norm_reaches_every_net(norm):
    """The config keys build a module whose nets see the normalised frame (training and the
    control loop both take each net's input from ``net_input``): a dimmer, tinted copy of a
    frame is the same input only with channel_mean, a dimmer one with every norm."""
    cfg = validate(compose_config(["task=stack", f"network.input_norm={norm}",
                                   f"network.stage_input_norm={norm}"]))
    module = build_module(cfg, num_stages=2).eval()
    assert module.hparams.input_norm == norm
    frame = np.random.default_rng(1).integers(60, 200, (64, 64, 3), dtype=np.uint8)
    dim = (frame * np.array([0.5, 0.75, 0.625])).round().astype(np.uint8)
    grey = (frame * 0.6).round().astype(np.uint8)
    for net in ("stage", reach_net(0), reached_net(1)):
        a, b, c = (module.net_input(net, module.images_to_input(x)) for x in (frame, dim, grey))
        assert torch.allclose(a, b, atol=0.01) == (norm == "channel_mean")
        assert torch.allclose(a, c, atol=0.05) == (norm != "none")


def test_the_stage_net_takes_its_own_input_norm():
    """network.stage_input_norm: the stage net sees the frame so normalised, the reaching
    nets input_norm's; in the control loop (forward) and in training (losses) alike."""
    cfg = validate(compose_config(["task=stack", "network.input_norm=chroma_luma"]))
    assert cfg.network.stage_input_norm == "none"
    module = build_module(cfg, num_stages=2).eval()
    frames = random_batch(2, [0, 1, 1])["image"]
    x = module.images_to_input(frames)
    torch.testing.assert_close(module.net_input("stage", x), F.avg_pool2d(x, 2))
    torch.testing.assert_close(module.net_input(reach_net(1), x),
                               normalise_input(x, "chroma_luma"))
    with torch.no_grad():
        out = module(x)
        stage = module.heads["stage"](module.encoder("stage").encode(F.avg_pool2d(x, 2)).flatten(1))
        torch.testing.assert_close(out["stage_logits"], stage)
        one_norm = compose_config(["task=stack", "network.stage_input_norm=null"])
        same = build_module(validate(one_norm), num_stages=2).eval()
        same.load_state_dict(module.state_dict())
        assert same.norms == {"reach": "chroma_luma", "stage": "chroma_luma"}
        other = same(x)
        torch.testing.assert_close(other["action"], out["action"])
        assert not torch.allclose(other["stage_logits"], out["stage_logits"])
    assert torch.isfinite(module.losses(random_batch(2, [0, 1, 1]))["stage_loss"])
    with pytest.raises(ValueError, match="per-net encoders"):
        SelfReplayModule(num_stages=2, keypoints=4, shared_encoder=True, stage_downsample=1,
                         input_norm="chroma", stage_input_norm="none")
    with pytest.raises(ConfigError, match="^network.stage_input_norm:"):
        validate(compose_config(["network=dsae_shared", "network.stage_input_norm=none"]))


def test_uint8_frames_are_required():
    module = SelfReplayModule(num_stages=2, keypoints=4)
    with pytest.raises(TypeError, match="uint8"):
        module.predict(np.zeros((64, 64, 3), np.float32))


@pytest.mark.filterwarnings("ignore:You defined a `validation_step` but have no:UserWarning")
def test_training_learns_reach_and_stage_on_squares():
    """Trainer.fit on square frames: reach MSE falls fourfold, the stage is told apart."""
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    train = DataLoader(FrameDataset(square_frames(2048, rng)), batch_size=32, shuffle=True)
    val = DataLoader(FrameDataset(square_frames(256, rng)), batch_size=128)
    module = SelfReplayModule(num_stages=2, keypoints=8, image_size=32)
    trainer = quiet_trainer(max_steps=200)
    (initial,) = trainer.validate(module, val, verbose=False)
    trainer.fit(module, train)
    (final,) = trainer.validate(module, val, verbose=False)
    assert final["val/reach_mse"] < 0.25 * initial["val/reach_mse"]
    assert final["val/stage_acc"] > 0.9
    assert final["val/loss"] < initial["val/loss"]
    assert 0 <= final["val/reached_recall"] <= 1 and 0 <= final["val/reached_acc"] <= 1


@pytest.mark.filterwarnings("ignore:You defined a `validation_step` but have no:UserWarning")
def test_a_downsampled_stage_net_sees_the_averaged_frame_and_still_tells_stages_apart():
    torch.manual_seed(0)
    module = SelfReplayModule(num_stages=2, keypoints=8, image_size=32, stage_downsample=2)
    assert module.encoder("stage").soft_argmax.height == 8
    assert module.encoder(reach_net(0)).soft_argmax.height == 16
    images = module.images_to_input(random_batch(2, [0, 1, 1], size=32)["image"])
    with torch.no_grad():
        averaged = images.reshape(3, 3, 16, 2, 16, 2).mean(dim=(3, 5))
        expected = module.heads["stage"](module.encoder("stage").encode(averaged).flatten(1))
        torch.testing.assert_close(module(images)["stage_logits"], expected)
    rng = np.random.default_rng(0)
    train = DataLoader(FrameDataset(square_frames(2048, rng)), batch_size=32, shuffle=True)
    val = DataLoader(FrameDataset(square_frames(256, rng)), batch_size=128)
    trainer = quiet_trainer(max_steps=200)
    trainer.fit(module, train)
    (final,) = trainer.validate(module, val, verbose=False)
    assert final["val/stage_acc"] > 0.9
    for bad in (dict(stage_downsample=3), dict(stage_downsample=2, shared_encoder=True)):
        with pytest.raises(ValueError, match="stage_downsample"):
            SelfReplayModule(num_stages=2, keypoints=4, image_size=32, **bad)


def test_same_seed_same_predictions():
    batch = random_batch(2, [0, 1, 1, 0], seed=3)

    def trained_predictions(seed: int) -> dict[str, np.ndarray]:
        torch.manual_seed(seed)
        module = SelfReplayModule(num_stages=2, keypoints=4)
        optimizer = module.optimizer()
        for _ in range(3):
            optimizer.zero_grad()
            module.losses(batch)["loss"].backward()
            optimizer.step()
        return module.predict(batch["image"])

    first, again, other = trained_predictions(0), trained_predictions(0), trained_predictions(1)
    for key in first:
        np.testing.assert_array_equal(first[key], again[key])
    assert not np.array_equal(first["action"], other["action"])


def test_stage_labels_beyond_num_stages_are_rejected():
    module = SelfReplayModule(num_stages=2, keypoints=4)
    with pytest.raises(ValueError, match="stage labels"):
        module.losses(random_batch(2, [0, 2]))


def test_state_dict_round_trip_keeps_predictions():
    torch.manual_seed(0)
    module = SelfReplayModule(num_stages=2, keypoints=4, shared_encoder=True, hidden=(32,))
    restored = SelfReplayModule(**module.hparams)
    restored.load_state_dict(module.state_dict())
    images = random_batch(2, [0, 1])["image"]
    for key, value in module.predict(images).items():
        np.testing.assert_array_equal(value, restored.predict(images)[key])


@pytest.mark.parametrize("shared_encoder", [False, True])
def test_predict_shapes_ranges_and_mode(shared_encoder):
    module = SelfReplayModule(num_stages=3, keypoints=4, shared_encoder=shared_encoder)
    frame = np.random.default_rng(0).integers(0, 256, (64, 64, 3), dtype=np.uint8)
    frame.flags.writeable = False  # rendered frames may be read-only views
    single = module.predict(frame)
    assert single["stage_probs"].shape == (1, 3)
    assert single["action"].shape == (1, 3, 4)
    assert single["reached_prob"].shape == (1, 3)
    module.train()
    batch = module.predict(torch.from_numpy(np.stack([frame] * 5)))
    assert module.training
    assert batch["stage_probs"].shape == (5, 3) and batch["action"].shape == (5, 3, 4)
    assert batch["reached_prob"].shape == (5, 3)
    np.testing.assert_allclose(batch["stage_probs"].sum(1), 1, rtol=1e-5)
    assert np.abs(batch["action"]).max() <= 1
    assert ((batch["reached_prob"] >= 0) & (batch["reached_prob"] <= 1)).all()
    np.testing.assert_allclose(batch["action"][0], single["action"][0], rtol=1e-5, atol=1e-6)
    module.eval()
    module.predict(frame)
    assert not module.training


def test_keypoint_figure():
    module = SelfReplayModule(num_stages=2, keypoints=6)
    images = random_batch(2, [0] * 6)["image"].numpy()
    figure = keypoint_figure(module, images, net=reached_net(1))
    assert figure.dtype == np.uint8 and figure.shape == (4 * 64 * 4, 3 * 64 * 4, 3)
    # First panel of a row: the frame upscaled; third panel: the same frame with dots on it.
    row = figure[:256]
    np.testing.assert_array_equal(row[:, :256], images[0].repeat(4, 0).repeat(4, 1))
    assert not np.array_equal(row[:, 512:], row[:, :256])
    # The reconstruction panel is grey.
    assert (row[:, 256:512, 0] == row[:, 256:512, 1]).all()
    assert keypoint_figure(module, images[0]).shape == (256, 768, 3)
    with pytest.raises(ValueError, match="unknown net"):
        keypoint_figure(module, images, net="reach_5")
    downsampled = SelfReplayModule(num_stages=2, keypoints=6, stage_downsample=2)
    assert keypoint_figure(downsampled, images[0]).shape == (256, 768, 3)


def test_log_pose_transform_round_trips_and_weighs_millimetres_near_the_bottleneck():
    from srlab.learning.learner import SelfReplayModule

    module = SelfReplayModule(num_stages=1, keypoints=4, head="pose", pose_transform="log",
                              pose_scale=(0.005, 0.005, 0.005, 0.05))
    pose = torch.tensor([[0.0, 0.001, -0.2, 0.5], [-0.03, 0.004, 0.0, -0.01]])
    target = module.reach_head.encode(pose)
    torch.testing.assert_close(module.reach_head.decode(target), pose, atol=1e-6, rtol=1e-5)
    # 1 mm next to the bottleneck moves the target as much as about 4 cm does 20 cm away.
    near = module.reach_head.encode(torch.tensor([[0.001, 0, 0, 0]]))[0, 0]
    far = (module.reach_head.encode(torch.tensor([[0.24, 0, 0, 0]]))
           - module.reach_head.encode(torch.tensor([[0.20, 0, 0, 0]])))[0, 0]
    assert abs(float(near - far)) < 0.05 * float(near)


@pytest.mark.filterwarnings("ignore:You defined a `validation_step` but have no:UserWarning")
@pytest.mark.parametrize("schedule, final_fraction", [("constant", 1.0), ("cosine", 0.01)])
def test_the_learning_rate_schedule_ends_where_it_says(schedule, final_fraction):
    rng = np.random.default_rng(0)
    train = DataLoader(FrameDataset(square_frames(64, rng)), batch_size=16)
    module = SelfReplayModule(num_stages=2, keypoints=4, image_size=32, lr=1e-3,
                              lr_schedule=schedule)
    trainer = quiet_trainer(max_epochs=2, limit_val_batches=0)
    trainer.fit(module, train)
    assert trainer.optimizers[0].param_groups[0]["lr"] == pytest.approx(1e-3 * final_fraction,
                                                                         rel=1e-3)


def test_implied_pose_inverts_the_proportional_law_and_the_pose_transform():
    velocity = SelfReplayModule(num_stages=1, keypoints=4, gains=(5.0, 4.0),
                                limits=(0.1, 0.1, 0.1, 0.8))
    # A command of 0.5 of the 0.1 m/s limit at gain 5/s stands for a bottleneck 1 cm away.
    implied = velocity.implied_pose(torch.tensor([[0.5, 0.0, -0.25, 0.5]]))
    torch.testing.assert_close(implied, torch.tensor([[0.01, 0.0, -0.005, 0.1]]))
    pose = SelfReplayModule(num_stages=1, keypoints=4, head="pose", pose_transform="log",
                            pose_scale=(0.005, 0.005, 0.005, 0.05))
    rel = torch.tensor([[0.012, -0.003, 0.0, 0.02]])
    torch.testing.assert_close(pose.implied_pose(pose.reach_head.encode(rel)), rel)


@pytest.mark.parametrize("head", ["velocity", "pose"])
def test_a_known_height_replaces_the_networks_view_of_it(head):
    """``predict(images, dz)``: the vertical command is the proportional law on dz, and r_j
    cannot fire unless dz is inside the tolerance; the horizontal command stays the net's."""
    torch.manual_seed(0)
    module = SelfReplayModule(num_stages=2, keypoints=4, head=head, gains=(5.0, 4.0),
                              limits=(0.1, 0.1, 0.1, 0.8), tolerance=(0.004, 10.0))
    images = np.random.default_rng(0).integers(0, 256, (3, 64, 64, 3), dtype=np.uint8)
    free = module.predict(images)
    near = module.predict(images, dz=np.array([0.002, -0.001]))
    far = module.predict(images, dz=np.array([0.05, -0.05]))
    # 2 mm at gain 5 is 1 cm/s, a tenth of the speed limit; the net's horizontal part kept
    # unless the norm clip shortens it.
    np.testing.assert_allclose(near["action"][:, 0, 2], 0.1, rtol=1e-5)
    np.testing.assert_allclose(near["action"][:, 1, 2], -0.05, rtol=1e-5)
    horizontal = np.linalg.norm(free["action"][..., :2], axis=-1)
    if head == "velocity":
        unclipped = np.hypot(horizontal, near["action"][..., 2]) <= 1
        np.testing.assert_allclose(near["action"][..., :2][unclipped],
                                   free["action"][..., :2][unclipped], rtol=1e-5)
    np.testing.assert_array_equal(far["reached_prob"], 0.0 if head == "velocity" else
                                  far["reached_prob"])
    assert (far["reached_prob"] < 0.01).all()
    np.testing.assert_allclose(np.linalg.norm(far["action"][..., :3], axis=-1), 1.0, rtol=1e-5)
    assert (far["action"][:, 0, 2] > 0).all() and (far["action"][:, 1, 2] < 0).all()
    np.testing.assert_array_equal(near["stage_probs"], free["stage_probs"])


def test_near_slope_is_the_estimates_slope_against_the_truth_at_the_bottleneck(monkeypatch):
    module = SelfReplayModule(num_stages=1, keypoints=4, image_size=32)
    # Two frames within 4 mm, read at half the x and y offset and a quarter of the yaw; one
    # frame 5 cm off, read as zero, which the slope must leave out.
    target = torch.tensor([[0.002, -0.001, 0.0, 0.01], [-0.003, 0.002, 0.0, -0.02],
                           [0.05, 0.0, 0.0, 0.0]])
    estimate = target * torch.tensor([0.5, 0.5, 1.0, 0.25])
    estimate[2] = 0.0
    predictions = {"stage_logits": torch.zeros(3, 1), "reached_logits": torch.zeros(3),
                   "reached_target": torch.zeros(3), "relative_pose": estimate,
                   "relative_pose_target": target}
    losses = {"loss": torch.zeros(()), "reach_loss": torch.zeros(())}
    monkeypatch.setattr(module, "_run", lambda batch: (losses, predictions))
    logged = {}
    monkeypatch.setattr(module, "log", lambda name, value, **kw: logged.__setitem__(name, value))
    module.on_validation_epoch_start()
    module.validation_step({"stage": torch.zeros(3, dtype=torch.long)}, 0)
    module.on_validation_epoch_end()
    assert float(logged["val/near_slope_xy"]) == pytest.approx(0.5)
    assert float(logged["val/near_slope_yaw"]) == pytest.approx(0.25)


def test_a_one_stage_module_has_no_stage_net_and_loads_checkpoints_that_had_one():
    module = SelfReplayModule(num_stages=1, keypoints=4, image_size=32)
    assert module.nets == (reach_net(0), reached_net(0)) and "stage" not in module.encoders
    images = torch.randint(0, 256, (5, 32, 32, 3), dtype=torch.uint8)
    out = module.predict(images)
    np.testing.assert_array_equal(out["stage_probs"], np.ones((5, 1)))
    batch = {"image": images, "stage": torch.zeros(5, dtype=torch.long),
             "action": torch.zeros(5, 4), "reached": torch.ones(5),
             "relative_pose": torch.zeros(5, 4)}
    losses = module.losses(batch)
    assert float(losses["stage_loss"]) == 0.0 and losses["loss"].requires_grad
    # A checkpoint from when one-stage modules trained a stage DSAE too: its reach and
    # reached weights load, the stage net's are dropped.
    old = module.state_dict()
    old.update({f"encoders.stage.{k}": v for k, v in module.encoders[reach_net(0)].state_dict().items()})
    old.update({f"heads.stage.{k}": v for k, v in module.heads[reach_net(0)].state_dict().items()})
    again = SelfReplayModule(num_stages=1, keypoints=4, image_size=32)
    again.load_state_dict(old)
    np.testing.assert_array_equal(again.predict(images)["action"], out["action"])
