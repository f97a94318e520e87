"""Deterministic, atomic ``.npz`` files: the same arrays always give the same bytes.

``numpy.savez`` stamps each member with the current time; here every member carries a fixed
date, members are sorted, and the file appears under its name only once it is complete, so a
killed process never leaves a half-written file behind.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np

_EPOCH = (1980, 1, 1, 0, 0, 0)


def write_npz(path: Path, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any] | None = None,
              compress: bool = True) -> None:
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(tmp, "w", compression=method) as zf:
        if meta is not None:
            info = zipfile.ZipInfo("meta.json", _EPOCH)
            info.compress_type = method
            zf.writestr(info, json.dumps(meta, sort_keys=True))
        for name in sorted(arrays):
            buf = io.BytesIO()
            array = np.asarray(arrays[name])  # (ascontiguousarray would make 0-d arrays 1-d)
            if not array.flags.c_contiguous:
                array = array.copy(order="C")
            np.lib.format.write_array(buf, array, allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", _EPOCH)
            info.compress_type = method
            zf.writestr(info, buf.getvalue())
        zf.fp.flush()
        os.fsync(zf.fp.fileno())
    tmp.replace(path)


def read_meta(path: Path) -> dict[str, Any] | None:
    """The meta of a file written by :func:`write_npz`, without reading its arrays."""
    with zipfile.ZipFile(path) as zf:
        return json.loads(zf.read("meta.json")) if "meta.json" in zf.namelist() else None


def read_npz(path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any] | None]:
    """Arrays and meta of a file written by :func:`write_npz`; raises on a corrupt file."""
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
        meta = json.loads(zf.read("meta.json")) if "meta.json" in names else None
        arrays = {n[:-4]: np.lib.format.read_array(io.BytesIO(zf.read(n)), allow_pickle=False)
                  for n in names if n.endswith(".npy")}
    return arrays, meta
