"""Which networks a fit keeps: the epoch with the lowest near-bottleneck validation error
(``network.select=near_error``), and a moving average of the weights (``network.ema_decay``)."""

import csv
import json

import torch

from conftest import SMOKE_RUN, run_srlab

THREE_EPOCHS = ("phase=train", "budget.epochs=3", "logger=csv")


def _weights(run_dir) -> dict:
    return torch.load(run_dir / "policy.ckpt", map_location="cpu", weights_only=False)["state_dict"]


def _near_errors(run_dir) -> dict[int, float]:
    """Per epoch, the logged ``val/near_error_mm`` (from the csv logger)."""
    [path] = run_dir.rglob("metrics.csv")
    out = {}
    for row in csv.DictReader(path.open()):
        if row.get("val/near_error_mm"):
            out[int(row["epoch"])] = float(row["val/near_error_mm"])
    return out


def test_near_error_keeps_the_epoch_with_the_lowest_validation_error(finished_run, tmp_path):
    last, best = tmp_path / "last", tmp_path / "best"
    for run_dir, select in ((last, "last"), (best, "near_error")):
        result = run_srlab(*SMOKE_RUN, *THREE_EPOCHS, f"data_from={finished_run}",
                           f"network.select={select}", f"hydra.run.dir={run_dir}")
        assert result.returncode == 0, result.stderr[-2000:]
    errors = _near_errors(best)
    assert sorted(errors) == [0, 1, 2]
    final = json.loads((best / "results.json").read_text())["training"]["final_metrics"]
    assert {"val/near_slope_xy", "val/near_slope_yaw"} <= set(final)  # (logged every epoch)
    kept = json.loads((best / "results.json").read_text())["training"]["kept"]
    epoch = min(errors, key=errors.get)
    assert kept["rule"] == "near_error" and kept["epoch"] == epoch
    assert abs(kept["val_near_error_mm"] - errors[epoch]) < 1e-4
    assert json.loads((last / "results.json").read_text())["training"]["kept"] == \
        {"epoch": 2, "rule": "last"}
    # The same fit (same seed, same data) up to the kept epoch: the files differ unless that
    # epoch is the last.
    same = all(torch.equal(a, b) for a, b in zip(_weights(last).values(), _weights(best).values()))
    assert same == (epoch == 2)
    assert not (best / "checkpoints").exists()  # the resume and best files go with the fit


def test_a_moving_average_of_the_weights_is_what_the_fit_keeps(finished_run, tmp_path):
    runs = {}
    for decay in (0.0, 0.5):
        run_dir = tmp_path / f"ema{decay}"
        result = run_srlab(*SMOKE_RUN, *THREE_EPOCHS, f"data_from={finished_run}",
                           f"network.ema_decay={decay}", f"hydra.run.dir={run_dir}")
        assert result.returncode == 0, result.stderr[-2000:]
        runs[decay] = _weights(run_dir)
    plain, averaged = runs[0.0], runs[0.5]
    assert plain.keys() == averaged.keys()
    assert any(not torch.equal(plain[k], averaged[k]) for k in plain
               if plain[k].is_floating_point())
