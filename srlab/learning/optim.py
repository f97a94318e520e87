"""The optimiser of every trained method: Adam, with an optional cosine rate schedule."""

from __future__ import annotations

import lightning as L
import torch


def adam(module: L.LightningModule) -> torch.optim.Optimizer:
    """Adam on ``module``'s parameters with its ``hparams`` ``lr`` and ``weight_decay``."""
    return torch.optim.Adam(module.parameters(), lr=module.hparams.lr,
                            weight_decay=module.hparams.weight_decay)


def adam_with_schedule(module: L.LightningModule):
    """:func:`adam`; with ``lr_schedule="cosine"`` and a Trainer, the rate decays along a
    cosine to 1% of ``lr`` over the fit's steps, so the last epochs settle the fine precision
    that a constant rate keeps shaking."""
    hparams = module.hparams
    optimizer = adam(module)
    if hparams.lr_schedule != "cosine" or module._trainer is None:
        return optimizer
    steps = max(1, int(module.trainer.estimated_stepping_batches))
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=steps,
                                                          eta_min=0.01 * hparams.lr)
    return {"optimizer": optimizer, "lr_scheduler": {"scheduler": schedule, "interval": "step"}}
