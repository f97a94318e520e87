"""Active Self-Replay: spend the robot's time where the networks are still wrong.

Per stage j, after ``random_cycles`` Random Self-Replay returns (at most half of the budget's
``trajectories_per_stage``), rounds alternate:

1. train stage j's reaching and reached networks on the stage's data so far, warm-started from
   the previous round (a one-stage :class:`srlab.learning.learner.SelfReplayModule`);
2. search start poses that maximise the networks' error with a cross-entropy method: every
   candidate is physically visited by the robot and its error measured on the image it sees
   there against the label its pose gives. With ``visits=return`` (default) each candidate
   starts a Self-Replay return to the bottleneck, recorded as an ordinary trajectory: the
   frames on the way back are the data, and a candidate costs what a random start costs;
3. with ``visits=tour`` the candidates are instead toured in one recorded drive (nearest
   first), then the ``returns_per_round`` worst are returned from. The drive between far
   candidates costs about a third of a stage's frames and brings few near the bottleneck,
   which is why it is not the default;

until no candidate of a round has an error above ``error_threshold`` (the paper's delta_err) or
the stage's frame budget is spent. The budget is ``frames_per_stage``, or by default what Random
Self-Replay collects with the run's budget: ``trajectories_per_stage`` times the mean length of
the stage's random returns, so that both collectors can be compared at equal frames.

Crash safety is that of the random collector: the state (CEM distribution, the round's
candidates and their errors so far, pending returns) is saved after every trajectory file, and
the round's networks after their training, so a killed collection loses at most the trajectory
in flight.
"""

from __future__ import annotations

import logging
import math
import numpy as np
import torch
from torch.utils.data import DataLoader

from srlab.collectors.collect import RandomCollector
from srlab.collectors.search import CrossEntropySearch, nearest_first
from srlab.data.dataset import DatasetError, active_networks, read_active_networks
from srlab.demonstration.demo import reconstruct_held
from srlab.learning.augment import Augmentation, shuffle_others
from srlab.learning.datamodule import EpochShuffle, FrameDataset
from srlab.learning.labels import reach_action, reached, relative_bottleneck
from srlab.seeding import COLLECT, generator
from srlab.sim.geometry import wrap_angle

log = logging.getLogger(__name__)

ACTIVE = 11  # sub-stream of COLLECT for the searches


class ActiveCollector(RandomCollector):
    """Active Self-Replay; the random part and the stage-to-stage replay are the random
    collector's. The in-collection networks are built and trained as the run's own."""

    def __init__(self, cfg, labels, task, robot, demo, store, trajectories_per_stage, seed,
                 run_cfg):
        """``run_cfg``: the run's whole config (the networks are built as for training)."""
        super().__init__(cfg, labels, task, robot, demo, store, trajectories_per_stage, seed)
        self.run_cfg = run_cfg
        self.tolerance = (run_cfg.task.reached_position, run_cfg.task.reached_yaw_deg)
        self.model = None

    @classmethod
    def from_config(cls, cfg, task, robot, demo, store):
        return cls(cfg.collector, cfg.labels, task, robot, demo, store,
                   cfg.budget.trajectories_per_stage, cfg.seed, cfg)

    @property
    def random_cycles(self) -> int:
        """M: ``collector.random_cycles``, at most half of ``trajectories_per_stage`` so that
        small budgets still leave room for active rounds."""
        return max(1, min(self.cfg.random_cycles, self.per_stage // 2))

    # -- the search space: start poses as offsets from the bottleneck ---------------------------
    def box(self, stage: int) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of (dx, dy, dz, dyaw) offsets from the bottleneck that are searched."""
        cfg = self.cfg
        bottleneck = self.bottleneck(stage)
        half_yaw = math.radians(cfg.yaw_range_deg) / 2
        xy = np.asarray(cfg.xy_range, float)
        dz = max(0.0, cfg.z_max - bottleneck[2])
        return np.array([-xy[0], -xy[1], 0.0, -half_yaw]), np.array([xy[0], xy[1], dz, half_yaw])

    def random_offsets(self, stage: int, rng: np.random.Generator, n: int) -> np.ndarray:
        """(n, 4) offsets drawn as the random collector draws its start poses (near and far)."""
        bottleneck = self.bottleneck(stage)
        starts = np.array([self.start_around_bottleneck(stage, rng) for _ in range(n)])
        offsets = starts - bottleneck
        offsets[:, 3] = wrap_angle(offsets[:, 3])
        return offsets

    def to_pose(self, stage: int, offset: np.ndarray) -> np.ndarray:
        bottleneck = self.bottleneck(stage)
        pose = bottleneck + offset
        pose[3] = wrap_angle(pose[3])
        low, high = np.asarray(self.robot.cfg.workspace_low), np.asarray(self.robot.cfg.workspace_high)
        pose[:3] = np.clip(pose[:3], low, high)
        return pose

    # -- the networks ---------------------------------------------------------------------------
    def _new_model(self):
        from srlab.learning.train import build_module, eval_device

        device = eval_device(self.run_cfg.trainer.accelerator)
        return build_module(self.run_cfg, num_stages=1).to(device)

    def _model_path(self, stage: int):
        return active_networks(self.store.root, stage)

    def train_round(self, stage: int, round_: int) -> dict:
        """Fit the stage's networks on its data so far (warm start); saved for a resume."""
        frames = self.store.load(mapped=self.store.maps_frames(self.run_cfg.trainer.frames))
        index = np.flatnonzero(frames.stages == stage)
        frames.stages = np.zeros_like(frames.stages)
        data = FrameDataset(frames, index, self.labels, self.limits, self.tolerance,
                            Augmentation.of(self.run_cfg.network), seed=self.seed * 1000 + stage)
        torch.manual_seed(int(generator(self.seed, COLLECT, ACTIVE, stage, round_).integers(2**31)))
        if self.model is None:
            self.model = self._new_model()
        model = self.model
        optimiser = model.optimizer()
        sampler = EpochShuffle(data, seed=self.seed * 1000 + stage)
        loader = DataLoader(data, batch_size=self.run_cfg.budget.batch_size, sampler=sampler)
        model.train()
        losses = []
        for epoch in range(self.cfg.epochs_per_round):
            sampler.set_epoch(round_ * self.cfg.epochs_per_round + epoch)
            for batch in loader:
                batch = {k: v.to(model.device) for k, v in batch.items()}
                loss = model.losses(batch)["loss"]
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
                losses.append(float(loss.detach()))
        torch.save(model.state_dict(), self._model_path(stage))
        return {"train_frames": len(index), "final_loss": float(np.mean(losses[-10:]))}

    def _load_model(self, stage: int) -> None:
        self.model = self._new_model()
        try:
            self.model.load_state_dict(
                read_active_networks(self.store.root, stage, self.model.device))
        except DatasetError as err:
            raise DatasetError(f"{err}; move it away to retrain this round") from None

    def errors(self, images: np.ndarray, poses: np.ndarray, stage: int,
               segments: np.ndarray | None = None,
               rng: np.random.Generator | None = None) -> np.ndarray:
        """(N,) the networks' error on frames, by ``collector.error_metric``; with
        ``segments`` (N, H, W) and ``collector.shuffled_views`` > 0, the mean over the frame
        and that many copies with the other objects shuffled (:func:`shuffle_others`, drawn
        from ``rng``): the error the robot can expect at this pose once the other objects
        stand elsewhere, as at test time, where the one demo scene cannot show it.

        Per frame, by ``collector.error_metric``:

        ``relative`` (default): the bottleneck error the reaching output implies (the action
        error times speed limit / gain: metres and radians of a proportional command) over
        how far the bottleneck is, at least the task's reached tolerance, squared and summed
        over position and yaw; plus the reached classifier's squared error. An error of a few
        mm matters next to the bottleneck, where it decides the interaction, and not 20 cm
        away, so the search goes where the alignment is decided.
        ``absolute``: the mean squared error of the normalised action plus the reached
        classifier's squared error, the same wherever the pose is.
        """
        views = self.cfg.shuffled_views if segments is not None else 0
        if views and rng is None:
            raise ValueError("ActiveCollector.errors: shuffled views need an rng")
        if views:
            copies = [images] + [np.stack([shuffle_others(im, seg, rng)
                                           for im, seg in zip(images, segments)])
                                 for _ in range(views)]
            flat = self.errors(np.concatenate(copies), np.tile(poses, (views + 1, 1)), stage)
            return flat.reshape(views + 1, len(images)).mean(axis=0)
        rel = relative_bottleneck(poses, np.repeat(self.bottleneck(stage)[None],
                                                   len(poses), axis=0))
        out = self.model.predict(images)
        action = out["action"][:, 0]
        label = reach_action(rel, self.labels, self.limits)
        reached_error = (out["reached_prob"][:, 0] - reached(rel, *self.tolerance)) ** 2
        if self.cfg.error_metric == "absolute":
            return ((action - label) ** 2).mean(1) + reached_error
        position, yaw_deg = self.tolerance
        to_position = self.limits[0] / self.labels.gain_linear
        to_yaw = self.limits[3] / self.labels.gain_yaw
        position_error = np.linalg.norm(action[:, :3] - label[:, :3], axis=1) * to_position
        yaw_error = np.abs(action[:, 3] - label[:, 3]) * to_yaw
        distance = np.maximum(np.linalg.norm(rel[:, :3], axis=1), position)
        turn = np.maximum(np.abs(rel[:, 3]), math.radians(yaw_deg))
        return (position_error / distance) ** 2 + (yaw_error / turn) ** 2 + reached_error

    # -- the whole collection ---------------------------------------------------------------------
    def run(self, progress_bar=None) -> dict:
        robot, demo = self.robot, self.demo
        if self.cfg.regrasps:
            reconstruct_held(demo, self.task, robot)  # (demo files from before it was kept)
        resumed = self.store.load_state()
        if resumed is None:
            robot.reset(demo.placement)
            state = {"stage": 0, "index": 0, "replays": [], "rounds": [], "active": None}
            self.store.save_state(state, robot.get_state())
        else:
            state, sim = resumed
            robot.set_state(sim)
            self.restore_interaction_ends(state)
            active = state.get("active")
            # The file holds the last trained round's networks: this round's if it trained,
            # else the previous round's, which this round warm-starts from.
            if active and (active["trained"] or active["round"] > 0):
                self._load_model(state["stage"])
        # Trajectory files, with no total: the frame budget ends a stage, not a count.
        self.progress_bar = progress_bar
        if progress_bar is not None:
            progress_bar.unit = "traj"
            progress_bar.reset(total=None)
            progress_bar.update(len(self.store.files()))
        while state["stage"] < demo.num_stages:
            j = state["stage"]
            self._collect_stage(j, state)
            self.replay_interaction(j, state)
            state["stage"], state["index"], state["active"] = j + 1, 0, None
            self.model = None
            self.store.save_state(state, robot.get_state())
            # The stage's networks only served its rounds (and their resume), unless the
            # final fit starts from them (network.warm_start).
            if not getattr(self.run_cfg.network, "warm_start", False):
                self._model_path(j).unlink(missing_ok=True)
        return {"replays": state["replays"], "robot_time_s": robot.sim_time, "resets": 1,
                "sizes": self.store.sizes(), "fingerprint": self.store.fingerprint(),
                "rounds": state["rounds"]}

    def _save(self, state: dict) -> None:
        self.store.save_state(state, self.robot.get_state())

    def _collect_stage(self, j: int, state: dict) -> None:
        cfg = self.cfg
        others = self.other_objects(j)
        # 1. Random Self-Replay cycles.
        cycles = self.random_cycles
        # (an explicit frame budget smaller than the random cycles' frames ends them early)
        while state["index"] < cycles and not (
                cfg.frames_per_stage and self.store.frames(j) >= cfg.frames_per_stage):
            if self.regrasp_due(j, state["index"], cycles):
                self.regrasp(j, state["index"], state)
            self.record_return(j, state["index"], self.sample_start(j, state["index"]), others,
                               {"kind": "random", "grasp": self.regrasped.get(j, 0)})
            state["index"] += 1
            self._save(state)
        if state["active"] is None:
            budget = cfg.frames_per_stage or int(round(
                self.store.frames(j) / cycles * self.per_stage))
            state["active"] = {"round": 0, "budget_frames": budget, "trained": False,
                               "iteration": 0, "cem": None, "candidates": [], "returns": None}
            self._save(state)
        active = state["active"]
        low, high = self.box(j)
        # 2. Rounds of training, search and returns.
        while not active.get("converged"):
            if self.store.frames(j) >= active["budget_frames"] or active["round"] >= cfg.max_rounds:
                break
            if not active["trained"]:
                fit = self.train_round(j, active["round"])
                active.update(trained=True, fit=fit)
                self._save(state)
            search = CrossEntropySearch(low, high, cfg.population, cfg.elites, cfg.min_std,
                                        initial=lambda rng, n, j=j: self.random_offsets(j, rng, n))
            if active["cem"] is not None:
                search.restore(active["cem"])
            while active["iteration"] < cfg.iterations and active["returns"] is None:
                # The population is drawn again on a resume: same stream, same search state.
                rng = generator(self.seed, COLLECT, ACTIVE, j, active["round"], active["iteration"])
                offsets = search.ask(rng)
                if cfg.visits == "tour":
                    remaining = active["budget_frames"] - self.store.frames(j)
                    visited, errors = self._visit(j, state, [self.to_pose(j, o) for o in offsets],
                                                  others, remaining, rng)
                else:
                    visited, errors = self._visit_by_returns(j, state, offsets, others)
                offsets = offsets[visited]
                if len(offsets) >= cfg.elites:
                    search.tell(offsets, errors)
                active["candidates"] += [[*map(float, o), float(e)] for o, e in zip(offsets, errors)]
                active["iteration"] += 1
                active["cem"], active["scores"] = search.state(), []
                self._save(state)
                if self.store.frames(j) >= active["budget_frames"]:
                    break
            candidates = np.asarray(active["candidates"], float)
            worst = float(candidates[:, 4].max()) if len(candidates) else 0.0
            if active["returns"] is None:
                # Visited by returns, every candidate already returned: a second return from
                # the same start would record the same frames again.
                chosen = []
                if cfg.visits == "tour":
                    order = np.argsort(candidates[:, 4])[::-1] if len(candidates) else []
                    chosen = [candidates[i, :4].tolist() for i in order[: cfg.returns_per_round]
                              if candidates[i, 4] > cfg.error_threshold]
                active["returns"] = {"starts": chosen, "done": 0}
                self._save(state)
            returns = active["returns"]
            while returns["done"] < len(returns["starts"]):
                if self.store.frames(j) >= active["budget_frames"]:
                    break
                start = self.to_pose(j, np.asarray(returns["starts"][returns["done"]]))
                self.record_return(j, state["index"], start, others,
                                   {"kind": "active_return", "round": active["round"]})
                state["index"], returns["done"] = state["index"] + 1, returns["done"] + 1
                self._save(state)
            recorded = returns["done"] if cfg.visits == "tour" else len(candidates)
            summary = {"stage": j, "round": active["round"], "max_error": worst,
                       "mean_error": float(candidates[:, 4].mean()) if len(candidates) else 0.0,
                       "candidates": len(candidates), "returns": recorded,
                       "frames": self.store.frames(j), **active.get("fit", {})}
            state["rounds"].append(summary)
            log.info("active stage %d round %d: worst error %.4f over %d candidates, %d returns, "
                     "%d frames", j, active["round"], worst, len(candidates),
                     recorded, summary["frames"])
            converged = worst <= cfg.error_threshold
            state["active"] = active = {**active, "round": active["round"] + 1, "trained": False,
                                        "iteration": 0, "cem": None, "candidates": [],
                                        "returns": None, "converged": converged}
            self._save(state)
            if converged:
                log.info("active stage %d: no start pose above error_threshold %.4f; done",
                         j, cfg.error_threshold)

    def _visit_by_returns(self, j: int, state: dict, offsets: np.ndarray,
                          others) -> tuple[np.ndarray, np.ndarray]:
        """``collector.visits=return``: from each candidate offset in turn, a Self-Replay
        return to the bottleneck, recorded as its own trajectory file (the drive out is not
        recorded, as the random collector's drive to its start is not); the candidate's
        error is the networks' on the return's first image, the one seen at the candidate.
        Errors are saved after every file, so a resumed collection goes on with the next
        candidate. Stops early when the stage's frame budget is spent. Returns the indices
        of the candidates visited and their errors."""
        active = state["active"]
        scores = active.setdefault("scores", [])
        for k in range(len(scores), len(offsets)):
            if self.store.frames(j) >= active["budget_frames"]:
                break
            images, poses, masks = self.record_return(
                j, state["index"], self.to_pose(j, offsets[k]), others,
                {"kind": "active_return", "round": active["round"],
                 "iteration": active["iteration"]})
            rng = generator(self.seed, COLLECT, ACTIVE, j, active["round"], active["iteration"], k)
            scores.append(float(self.errors(images[:1], poses[:1], j, masks[:1], rng)[0]))
            state["index"] += 1
            self._save(state)
        return np.arange(len(scores)), np.asarray(scores, float)

    def _visit(self, j: int, state: dict, poses: list[np.ndarray], others, max_frames: int,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """``collector.visits=tour``: drive through ``poses`` (nearest first), recording
        every frame as one trajectory file, until ``max_frames`` are recorded. Returns the
        indices of the poses reached and the networks' error on the image at each (its
        shuffled views drawn from ``rng``)."""
        robot = self.robot
        images, recorded, masks = [], [], []

        def record() -> None:
            images.append(robot.observe())
            recorded.append(robot.pose())
            masks.append(self.segments(others))

        visited, at = [], []
        with self.light(j, state["index"]):
            for k in nearest_first(robot.pose(), poses):
                if images and len(images) >= max_frames:
                    break
                robot.move_to(poses[k], on_step=record)
                record()
                visited.append(k)
                at.append(len(images) - 1)
        images, recorded = np.array(images, dtype=np.uint8), np.array(recorded)
        masks = np.array(masks, dtype=np.uint8)
        k = state["index"]
        self.store.write(j, k, images, recorded, self.bottleneck(j), masks,
                         {"kind": "active_visit"})
        self.advance(j)
        state["index"] = k + 1
        return np.array(visited), self.errors(images[at], recorded[at], j, masks[at], rng)
