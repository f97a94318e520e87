"""A Lightning callback: pictures of what the DSAEs see, at the end of validation epochs
(every ``every_n_epochs`` and the last; a run stopped early draws its last epoch at the end).

Each picture rows a few validation frames as [frame, reconstruction, keypoints on the frame]
(the paper's distractor figure). It is saved as a PNG under ``<run_dir>/figures/`` and handed
to the logger when the logger can take images.
"""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import lightning as L
import numpy as np

from srlab.learning.keypoint_figure import keypoint_figure


class KeypointFigure(L.Callback):
    def __init__(self, out_dir: Path, every_n_epochs: int = 5, frames: int = 4):
        self.out_dir = Path(out_dir)
        self.every = max(1, every_n_epochs)
        self.frames = frames
        self._validated: int | None = None  # the last epoch validated, and the last drawn
        self._drawn: int | None = None

    def _images(self, trainer) -> np.ndarray | None:
        dataset = trainer.datamodule.val_set if trainer.datamodule is not None else None
        if dataset is None or len(dataset) == 0:
            return None
        index = np.linspace(0, len(dataset) - 1, self.frames).astype(int)
        return np.stack([dataset.frame(int(i))[0].numpy() for i in index])

    def on_validation_epoch_end(self, trainer, pl_module) -> None:
        epoch = trainer.current_epoch
        last = trainer.max_epochs is not None and epoch == trainer.max_epochs - 1
        if trainer.sanity_checking:
            return
        self._validated = epoch
        if epoch % self.every == 0 or last:
            self._draw(trainer, pl_module, epoch)

    def on_train_end(self, trainer, pl_module) -> None:
        """A run that stopped before its last epoch (``budget.stop_within_tolerance``) still
        gets the picture of the epoch it stopped at."""
        if self._validated is not None and self._validated != self._drawn:
            self._draw(trainer, pl_module, self._validated)

    def _draw(self, trainer, pl_module, epoch: int) -> None:
        # (on several devices one process draws: each would write the same files)
        if not trainer.is_global_zero:
            return
        images = self._images(trainer)
        if images is None:
            return
        self._drawn = epoch
        self.out_dir.mkdir(parents=True, exist_ok=True)
        for net in (n for n in ("stage", "reach_0") if n in pl_module.heads):
            figure = keypoint_figure(pl_module, images, net=net)
            iio.imwrite(self.out_dir / f"keypoints_{net}_epoch{epoch:03d}.png", figure)
            log_image = getattr(trainer.logger, "log_image", None)
            if log_image is not None:
                log_image(key=f"keypoints/{net}", images=[figure], step=trainer.global_step)
