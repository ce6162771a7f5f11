"""Exceptions that the CLI turns into one-line messages and exit codes.

Every error a user can cause carries a message that names the key (or file) and the fix.
"""
from __future__ import annotations


class MesosteelError(Exception):
    """Base class: ``str(err)`` is the one-line message shown to the user."""

    exit_code = 1


class CaseError(MesosteelError):
    """Invalid case file or override: unknown key, wrong type, out of range, unstable dt,
    grid too large for memory. Raised before the first step."""

    exit_code = 2


class OutputError(MesosteelError):
    """The output directory cannot be used (exists without --force, not writable...)."""

    exit_code = 2


class WriteError(MesosteelError):
    """The file system refused an output during the run (disk full, quota, permissions
    changed). What was written is kept; the run continues with ``--restart``."""

    exit_code = 5


class CheckpointError(MesosteelError):
    """A checkpoint is missing, corrupt, or does not belong to this case."""

    exit_code = 3


class ModelRangeError(MesosteelError):
    """The state left the model's valid range (NaN/Inf, or a physical bound).

    Carries the field, the cell (or particle) index and the step, so the run stops with
    a message such as ``phi is nan at cell (3, 4, 5) at step 120``.
    """

    exit_code = 4

    def __init__(self, field: str, index, step: int, what: str = "is not finite", value=None):
        self.field = field
        self.index = tuple(int(i) for i in index) if index is not None else None
        self.step = int(step)
        self.what = what
        self.value = value
        where = "" if self.index is None else (
            f" at {'cell' if len(self.index) > 1 else 'particle'} {self.index if len(self.index) > 1 else self.index[0]}"
        )
        val = "" if value is None else f" (value {value!r})"
        super().__init__(f"{field} {what}{val}{where} at step {self.step}")


class Interrupted(MesosteelError):
    """The run was stopped by SIGINT/SIGTERM after writing a checkpoint."""

    exit_code = 130
