"""Training: one Lightning module and Trainer for every network config, on the run's dataset.

While training, ``<run_dir>/checkpoints/last.ckpt`` holds the state after the last finished
epoch; an interrupted fit resumes from it and ends with the same weights as an uninterrupted
one (every random draw of an epoch is keyed by the seed and the epoch, see
:mod:`srlab.learning.datamodule`). The finished networks are ``<run_dir>/policy.ckpt`` (weights and
hyperparameters only); the resume checkpoint is then removed.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import signal
import sys
import threading
import time
import zipfile
from pathlib import Path

import lightning as L
import torch
from hydra.utils import get_class
from lightning.pytorch.callbacks import EMAWeightAveraging, ModelCheckpoint
from omegaconf import OmegaConf

from callbacks.keypoints import KeypointFigure
from callbacks.tolerance_stop import StopWithinTolerance
from srlab.config import Config, TrainerConfig, config_dict, flat
from srlab.data.dataset import DatasetError, active_networks, read_active_networks
from srlab.learning.augment import Augmentation
from srlab.learning.datamodule import SelfReplayDataModule
from srlab.learning.labels import velocity_limits

log = logging.getLogger(__name__)
# Lightning sets its loggers to INFO when imported (after Hydra configured logging) and then
# reports devices and tips on every fit; srlab logs the device itself.
for _name in ("lightning.pytorch", "lightning.fabric"):
    logging.getLogger(_name).setLevel(logging.WARNING)
POLICY_FILE = "policy.ckpt"
RESUME_FILE = Path("checkpoints") / "last.ckpt"


class CheckpointError(ValueError):
    """A checkpoint file is truncated or not a checkpoint."""


def check_checkpoint(path: Path) -> None:
    """Refuse a truncated or foreign checkpoint in one line (torch checkpoints are zip files
    whose directory sits at the end, so a cut-off file fails this at once)."""
    if not zipfile.is_zipfile(path):
        raise CheckpointError(f"{path}: corrupt checkpoint (not a complete torch file)")


def sweep_group(run_dir: Path) -> str | None:
    """The name shared by the jobs of one multirun: the experiment, if any, and the sweep
    directory's name (``self_replay_table-2026-12-17_10-00-00``); None for a run of its own.
    Read from the ``multirun.yaml`` Hydra writes above the job directories before they start,
    so a later command on a job (a resume, another evaluation) names the same sweep."""
    multirun = run_dir.resolve().parent / "multirun.yaml"
    if not multirun.is_file():
        return None
    experiment = OmegaConf.load(multirun).hydra.runtime.choices.get("experiment")
    return "-".join(str(p) for p in (experiment, multirun.parent.name) if p not in (None, "null"))


def make_logger(cfg: Config, run_dir: Path):
    """The configured Lightning logger writing under ``run_dir``, or None. It is given the
    run's whole config, flattened (``task.name``, ``method.name``, ``seed``, ...); a wandb run
    of a multirun also joins the sweep's group (:func:`sweep_group`), its job type the method
    and its tags the task, method, collector and budget, for the dashboard's grouping."""
    if cfg.logger._target_ is None:
        return None
    kwargs = dict(cfg.logger.kwargs)
    if cfg.logger.name == "wandb":
        import wandb

        # wandb-core, the service a process's runs go through, logs to <cache>/wandb/logs/
        # core-debug-<second it started>.log (and its run folder links to that file): with the
        # user's cache, jobs starting in the same second would write the same file, and a job
        # after another in the same process would go on in the first's. Each run gets a
        # service and a cache of its own.
        wandb.teardown()
        os.environ["WANDB_CACHE_DIR"] = str(run_dir.resolve() / "wandb" / "cache")
        # wandb's own console lines (a deprecation notice, a run summary after the results
        # table) say nothing offline; srlab prints where the run is (srlab.app.finish_logger).
        wandb.setup(wandb.Settings(silent=True,
                                   mode="offline" if kwargs.get("offline") else "online"))
        kwargs.setdefault("name", f"{cfg.task.name}-{cfg.collector.name}-s{cfg.seed}")
        group = sweep_group(run_dir)
        if group is not None:
            kwargs.setdefault("group", group)
        kwargs.setdefault("job_type", cfg.method.name)
        kwargs.setdefault("tags", [f"{key}={getattr(cfg, key).name}"
                                   for key in ("task", "method", "collector", "budget")])
    logger = get_class(cfg.logger._target_)(save_dir=str(run_dir), **kwargs)
    logger.log_hyperparams(flat(config_dict(cfg)))
    return logger


def network_class(cfg: Config):
    return get_class(cfg.network._target_)


def module_kwargs(cfg: Config) -> dict:
    """The Lightning module's arguments from a run's config, except ``num_stages``."""
    net, head = cfg.network, cfg.head
    return dict(
        keypoints=cfg.task.keypoints, shared_encoder=net.shared_encoder, lr=net.lr,
        lr_schedule=net.lr_schedule, stage_downsample=net.stage_downsample,
        input_norm=net.input_norm, stage_input_norm=net.stage_input_norm, weight_decay=net.weight_decay, recon_weight=net.recon_weight,
        reached_pos_weight=net.reached_pos_weight, hidden=tuple(net.hidden),
        image_size=cfg.robot.image_size, head=head.node(), encoder=dict(net.encoder),
        gains=(float(cfg.labels.gain_linear), float(cfg.labels.gain_yaw)),
        limits=tuple(float(v) for v in velocity_limits(cfg.robot.max_linear_speed,
                                                       cfg.robot.max_yaw_rate)),
        tolerance=(float(cfg.task.reached_position), float(cfg.task.reached_yaw_deg)))


def build_module(cfg: Config, num_stages: int):
    return network_class(cfg)(num_stages=num_stages, **module_kwargs(cfg))


def warm_start(module, dataset: Path) -> None:
    """``network.warm_start``: every stage j's reach and reached nets of ``module`` take the
    weights of the active collector's last-round networks of stage j (the one-stage module
    in ``dataset/active_stage_<j>.pt``, whose nets are ``reach_0`` and ``reached_0``); the
    stage net keeps its initialisation."""
    state = module.state_dict()
    for j in range(module.num_stages):
        path = active_networks(dataset, j)
        if not path.exists():
            raise DatasetError(f"{path}: missing; network.warm_start starts from the active "
                               "collector's networks, which only a collection with "
                               "network.warm_start=true keeps")
        names = {"reach_0": f"reach_{j}", "reached_0": f"reached_{j}"}
        for key, value in read_active_networks(dataset, j, "cpu").items():
            kind, net, rest = key.split(".", 2)
            target = f"{kind}.{names.get(net, net)}.{rest}"
            if target not in state or state[target].shape != value.shape:
                raise DatasetError(f"{path}: {key} does not fit this run's networks (network "
                                   "and head keys must be the collection's)")
            state[target] = value
    module.load_state_dict(state)


def save_policy(trainer: L.Trainer, run_dir: Path) -> None:
    """The trained weights to ``run_dir/policy.ckpt``; the resume checkpoint is removed."""
    trainer.save_checkpoint(run_dir / POLICY_FILE, weights_only=True)
    shutil.rmtree((run_dir / RESUME_FILE).parent, ignore_errors=True)


def fit_facts(cfg: Config, trainer: L.Trainer, datamodule, seconds: float) -> dict:
    """What results.json keeps of a finished fit: epochs run, frames, time, rate, last metrics."""
    epochs = trainer.current_epoch
    samples = len(datamodule.train_set) * epochs
    return {"epochs": epochs, "train_frames": len(datamodule.train_set),
            "val_frames": len(datamodule.val_set), "seconds": seconds,
            "samples_per_second": samples / seconds if seconds > 0 else None,
            "final_metrics": {k: float(v) for k, v in trainer.callback_metrics.items()}}


def eval_device(accelerator: str) -> torch.device:
    """Where a trained network acts (``trainer.accelerator``): ``auto`` a CUDA GPU where one
    is present, else the CPU; ``gpu``/``cuda`` and ``mps`` refuse a machine without one."""
    if accelerator == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if accelerator in ("gpu", "cuda"):
        if not torch.cuda.is_available():
            raise RuntimeError(f"trainer.accelerator={accelerator}: no CUDA GPU on this machine")
        return torch.device("cuda")
    if accelerator == "mps" and not torch.backends.mps.is_available():
        raise RuntimeError("trainer.accelerator=mps: no MPS device on this machine")
    return torch.device(accelerator)


def load_checkpoint(module_class, run_dir: Path):
    """``run_dir/policy.ckpt`` as a ``module_class`` (a LightningModule), in eval mode on the
    CPU (``.to(eval_device(...))`` moves it); a truncated or unreadable file is refused in one
    line."""
    path = run_dir / POLICY_FILE
    check_checkpoint(path)
    try:
        module = module_class.load_from_checkpoint(path, map_location="cpu", weights_only=False)
    except (RuntimeError, KeyError, EOFError, OSError, ValueError, TypeError) as err:
        raise CheckpointError(f"{path}: unreadable checkpoint ({str(err).splitlines()[0]})") \
            from None
    return module.eval()


def per_device_batch(cfg: Config) -> int:
    """Frames each device takes of a step's ``budget.batch_size`` (``trainer.devices`` divides
    it, checked at compose time): the gradients averaged over the devices are then those of the
    whole batch, as on one device."""
    return cfg.budget.batch_size // cfg.trainer.devices


class _SpawnedFitState(L.Callback):
    """Rank 0's trainer state at the end of a fit spawned onto several processes, saved for the
    process that spawned them: Lightning hands that one only the weights and the last metrics,
    not the epochs run nor the callbacks' states (a stop, the kept epoch)."""

    def __init__(self, path: Path):
        self.path = path

    def on_fit_end(self, trainer, pl_module) -> None:
        trainer.save_checkpoint(self.path)  # (every rank calls it; rank 0 writes)

    def restore(self, trainer: L.Trainer) -> None:
        state = torch.load(self.path, map_location="cpu", weights_only=False)
        trainer.fit_loop.load_state_dict(state["loops"]["fit_loop"])
        for callback in trainer.callbacks:
            if callback.state_key in state.get("callbacks", {}):
                callback.load_state_dict(state["callbacks"][callback.state_key])
        self.path.unlink()


def resumable_fit(epochs: int, run_dir: Path, module: L.LightningModule, datamodule,
                  logger=None, callbacks=(), trainer_cfg: TrainerConfig | None = None,
                  **trainer_kwargs) -> tuple[L.Trainer, float]:
    """``epochs`` of ``module`` on ``datamodule`` by a Lightning Trainer that keeps
    ``run_dir/checkpoints/last.ckpt`` after every epoch and resumes from it when it exists;
    a Ctrl-C anywhere raises KeyboardInterrupt. ``trainer_cfg`` (the run's ``trainer`` keys;
    None: one device) says where it trains; with ``ddp_spawn`` the fit runs in spawned
    processes and this process's trainer is brought up to date afterwards. Returns the trainer
    and the fit's seconds."""
    trainer_cfg = trainer_cfg or TrainerConfig()
    resume = run_dir / RESUME_FILE
    # One file, last.ckpt, replaced after every epoch: enough to resume, and one copy on disk.
    checkpoint = ModelCheckpoint(dirpath=resume.parent, filename=resume.stem, save_top_k=1,
                                 enable_version_counter=False, every_n_epochs=1)
    spawned = _SpawnedFitState(resume.parent / "spawned_fit.ckpt") \
        if trainer_cfg.strategy == "ddp_spawn" else None
    trainer = L.Trainer(**{
        "max_epochs": epochs, "logger": logger if logger is not None else False,
        "callbacks": [checkpoint, *callbacks, *([spawned] if spawned else [])],
        # (CUDA has no deterministic kernels for some backward passes, adaptive pooling's
        # among them: there a warning, not a refusal; on the CPU every kernel is)
        "deterministic": True if eval_device(trainer_cfg.accelerator).type == "cpu" else "warn",
        "accelerator": trainer_cfg.accelerator, "devices": trainer_cfg.devices,
        "precision": trainer_cfg.precision,
        # (a stage without frames in one process's share of a batch leaves that stage's nets
        # without gradients there: DDP must look for such parameters every step)
        "strategy": "ddp_spawn_find_unused_parameters_true" if spawned else trainer_cfg.strategy,
        "default_root_dir": str(run_dir), "log_every_n_steps": 10,
        "enable_model_summary": False, "num_sanity_val_steps": 0,
        # srlab's samplers take each process's share themselves, in the one-device order
        # (srlab.learning.datamodule.EpochShuffle); Lightning's would shuffle it again.
        "use_distributed_sampler": False,
        # A bar on a terminal; in a log file its redraws would be thousands of lines.
        "enable_progress_bar": sys.stderr.isatty(), **trainer_kwargs})
    if spawned is not None:
        # (the spawned processes load the data for themselves; this one reports on it too)
        datamodule.setup("fit")
        if logger is not None:
            # Made here, so that the processes log to this one's run (a CSV version, a wandb
            # run), which the evaluation goes on logging to.
            _ = logger.experiment
    if resume.exists():
        check_checkpoint(resume)
        log.info("training resumes from %s", resume)
    start = time.perf_counter()
    with _ctrl_c_noted() as ctrl_c:
        try:
            trainer.fit(module, datamodule=datamodule,
                        ckpt_path=str(resume) if resume.exists() else None)
        except SystemExit:
            # Lightning turns Ctrl-C into sys.exit(1) after its own shutdown; it is an interrupt.
            if trainer.interrupted:
                raise KeyboardInterrupt from None
            raise
    if ctrl_c.is_set():
        # A Ctrl-C that landed in a finaliser is printed and swallowed by Python, and the fit
        # went on; it was still asked for, so the networks are not written.
        raise KeyboardInterrupt
    if spawned is not None:
        spawned.restore(trainer)
    return trainer, time.perf_counter() - start


def train(cfg: Config, run_dir: Path, num_stages: int, logger=None) -> dict:
    """Fit the networks on ``run_dir/dataset``; returns training facts for results.json."""
    L.seed_everything(cfg.seed, workers=True, verbose=False)
    datamodule = SelfReplayDataModule(
        run_dir / "dataset", cfg.labels,
        velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate),
        (cfg.task.reached_position, cfg.task.reached_yaw_deg), per_device_batch(cfg), cfg.seed,
        cfg.network.val_fraction, Augmentation.of(cfg.network), cfg.trainer.frames)
    module = build_module(cfg, num_stages)
    if cfg.network.warm_start:
        warm_start(module, run_dir / "dataset")
    callbacks = [KeypointFigure(run_dir / "figures")]
    if cfg.network.ema_decay:
        callbacks.append(EMAWeightAveraging(decay=cfg.network.ema_decay))
    selector = None
    if cfg.network.select == "near_error":
        selector = ModelCheckpoint(
            dirpath=(run_dir / RESUME_FILE).parent, filename="best", monitor="val/near_error_mm",
            mode="min", save_top_k=1, enable_version_counter=False)
        callbacks.append(selector)
    stop = None
    if cfg.budget.stop_within_tolerance:
        stop = StopWithinTolerance(1000 * cfg.task.reached_position, cfg.task.reached_yaw_deg,
                                   cfg.budget.stop_within_tolerance, cfg.budget.stop_patience)
        callbacks.append(stop)
    trainer, seconds = resumable_fit(cfg.budget.epochs, run_dir, module, datamodule, logger,
                                     callbacks, cfg.trainer)
    chosen = {"epoch": trainer.current_epoch - 1, "rule": cfg.network.select}
    if selector is not None and selector.best_model_path:
        # (no validation frames near a bottleneck, no such epoch: the last is kept)
        state = torch.load(selector.best_model_path, map_location="cpu", weights_only=False)
        module.load_state_dict(state["state_dict"])
        chosen.update(epoch=int(state["epoch"]), val_near_error_mm=float(selector.best_model_score))
    save_policy(trainer, run_dir)
    stopped = stop.stopped_epoch if stop is not None else None
    log.info("trained %d of %d epochs%s on %d frames (%s) in %.0f s", trainer.current_epoch,
             cfg.budget.epochs, "" if stopped is None else " (within the task's tolerance)",
             len(datamodule.train_set), trainer.strategy.root_device, seconds)
    return {**fit_facts(cfg, trainer, datamodule, seconds), "kept": chosen,
            "stopped_within_tolerance": stopped}


@contextlib.contextmanager
def _ctrl_c_noted():
    """Notes every Ctrl-C in an event and raises KeyboardInterrupt as Python's own handler does."""
    noted = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield noted
        return

    def handler(signum, frame):
        noted.set()
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield noted
    finally:
        # Lightning ignores further Ctrl-C while it shuts down; leave that as it set it.
        if signal.getsignal(signal.SIGINT) is handler:
            signal.signal(signal.SIGINT, previous)


def load_policy(cfg: Config, run_dir: Path):
    return load_checkpoint(network_class(cfg), run_dir).to(eval_device(cfg.trainer.accelerator))
