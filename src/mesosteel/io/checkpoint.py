"""Checkpoints: every state array of a model plus step, time, RNG state and run history,
in one HDF5 file with a SHA-256 checksum of each array and of the metadata, so corruption
is detected. (A checkpoint written before the metadata had its checksum is read without
that check.)"""
from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import h5py
import numpy as np

from ..errors import CheckpointError
from .atomic import atomic_h5

_NAME = re.compile(r"ckpt_(\d{8})\.h5$")


def _digest(a: np.ndarray) -> str:
    a = np.ascontiguousarray(a)
    return hashlib.sha256(a.tobytes() + str(a.dtype).encode() + str(a.shape).encode()).hexdigest()


def checkpoint_path(folder: Path, step: int) -> Path:
    return Path(folder) / f"ckpt_{step:08d}.h5"


def write_checkpoint(folder: Path, step: int, arrays: dict[str, np.ndarray], meta: dict, keep: int = 2) -> Path:
    """Write ``ckpt_<step>.h5`` atomically and remove all but the newest ``keep``."""
    folder = Path(folder)
    path = checkpoint_path(folder, step)
    with atomic_h5(path) as f:
        text = json.dumps(meta)
        f.attrs["meta"] = text
        f.attrs["meta_sha256"] = hashlib.sha256(text.encode()).hexdigest()
        g = f.create_group("state")
        for name, arr in arrays.items():
            a = np.asarray(arr)
            d = g.create_dataset(name, data=a)
            d.attrs["sha256"] = _digest(a)
    for old in list_checkpoints(folder)[:-keep]:
        old.unlink(missing_ok=True)
    return path


def list_checkpoints(folder: Path) -> list[Path]:
    folder = Path(folder)
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if _NAME.search(p.name))


def read_checkpoint(path: Path) -> tuple[dict[str, np.ndarray], dict]:
    """Read and verify a checkpoint; :class:`CheckpointError` names the file and the fix."""
    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            text = f.attrs["meta"]
            digest = f.attrs.get("meta_sha256")
            if digest is not None and digest != hashlib.sha256(str(text).encode()).hexdigest():
                raise CheckpointError(
                    f"{path}: its metadata (step, time, dt, random state, history) fails its checksum "
                    "(corrupt checkpoint); delete this file to restart from the previous checkpoint"
                )
            meta = json.loads(text)
            arrays = {}
            for name, d in f["state"].items():
                a = d[()]
                a = np.asarray(a)
                if d.attrs.get("sha256") != _digest(a):
                    raise CheckpointError(
                        f"{path}: array '{name}' fails its checksum (corrupt checkpoint); "
                        "delete this file to restart from the previous checkpoint"
                    )
                arrays[name] = a
    except CheckpointError:
        raise
    except (OSError, KeyError, ValueError) as exc:
        raise CheckpointError(
            f"{path}: cannot read checkpoint ({exc.__class__.__name__}: {exc}); "
            "delete this file to restart from the previous checkpoint"
        ) from None
    return arrays, meta


def latest_checkpoint(folder: Path) -> Path:
    ckpts = list_checkpoints(folder)
    if not ckpts:
        raise CheckpointError(f"{folder}: no checkpoint found; run the case again without --restart")
    return ckpts[-1]
