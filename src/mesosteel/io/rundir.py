"""Run directories: the marker that makes a folder mesosteel's own, and ``--force``.

A run directory is created with a marker file, :data:`MARKER` (JSON: the run's id, the
version and the creation time). ``--force`` replaces a run directory only when it carries
the marker and holds nothing but what a run writes (:func:`run_owned`); anything else in it
is named and nothing is deleted. The current directory and its parents are never cleared.
"""
from __future__ import annotations

import fnmatch
import json
import os
import shutil
import time
import uuid
from pathlib import Path

from ..errors import OutputError
from .atomic import atomic_write_text

#: the marker file written when a run directory is created
MARKER = ".mesosteel-run"

#: top-level files a run writes (names or patterns)
_FILES = ("case.toml", "summary.json", "diagnostics.csv", "run.log", MARKER, "*.xdmf", "*.csv", "*.gif")
#: top-level folders a run writes, and the files each may hold
_FOLDERS = {
    "fields": ("*.h5",),
    "particles": ("*.h5",),
    "checkpoints": ("ckpt_*.h5",),
    "previews": ("*.png", "*.gif"),
    "render": ("*.png",),
}
#: temporary files of an interrupted atomic write (io.atomic)
_TEMP = (".*.tmp*",)


def _matches(name: str, patterns) -> bool:
    return any(fnmatch.fnmatchcase(name, p) for p in patterns)


def foreign_entries(out: Path) -> list[Path]:
    """What in ``out`` a run did not write (empty list: all of it is mesosteel's)."""
    foreign = []
    for p in sorted(out.iterdir()):
        if p.is_symlink():
            foreign.append(p)
        elif p.is_dir():
            allowed = _FOLDERS.get(p.name)
            if allowed is None:
                foreign.append(p)
                continue
            for q in sorted(p.rglob("*")):
                if q.is_symlink() or q.is_dir() or q.parent != p or not _matches(q.name, allowed + _TEMP):
                    foreign.append(q)
        elif not _matches(p.name, _FILES + _TEMP):
            foreign.append(p)
    return foreign


def mark(out: Path) -> str:
    """Write the marker of a new run directory; return the run id."""
    run_id = uuid.uuid4().hex
    from .._version import __version__

    atomic_write_text(out / MARKER, json.dumps({"run_id": run_id, "mesosteel_version": __version__,
                                                "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")}) + "\n")
    return run_id


def is_run_dir(out: Path) -> bool:
    return (Path(out) / MARKER).is_file()


def _contains_cwd(out: Path) -> bool:
    cwd = Path.cwd().resolve()
    target = out.resolve()
    return target == cwd or target in cwd.parents


def clear(out: Path) -> None:
    """Empty the run directory ``out`` for ``--force``, or raise :class:`OutputError`
    naming why not (deleting nothing)."""
    out = Path(out)
    if _contains_cwd(out):
        raise OutputError(f"--out {out}: is the current directory or a parent of it; --force never empties it, "
                          "choose a new folder for the run")
    if not is_run_dir(out):
        raise OutputError(f"--out {out}: not a mesosteel run directory (no {MARKER} marker); --force only replaces "
                          "folders a run created: choose another --out, or empty it yourself")
    foreign = foreign_entries(out)
    if foreign:
        more = f" (and {len(foreign) - 1} more)" if len(foreign) > 1 else ""
        raise OutputError(f"--out {out}: holds {foreign[0]}{more}, which a run did not write; --force deletes "
                          "nothing: move it away or choose another --out")
    for p in out.iterdir():
        if p.is_dir():
            shutil.rmtree(p)
        else:
            os.unlink(p)
