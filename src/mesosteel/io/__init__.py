"""Writers and readers for run directories. They know arrays and names, not physics.

A run directory ``DIR`` holds::

    case.toml            the resolved case (every default written out)
    summary.json         key figures of the run
    diagnostics.csv      scalar diagnostics at every output
    fields.xdmf          ParaView time series of fields/*.h5   (grid models)
    particles.xdmf       ParaView time series of particles/*.h5 (particle models)
    fields/fields_00000100.h5 ...
    previews/*.png       mid-plane slices / particle plots with colour bar and time
    checkpoints/ckpt_00001000.h5
    run.log

Every file is written to a temporary name in the same folder and renamed into place.
"""
from .atomic import atomic_write, atomic_write_text
from .frames import read_frame, write_frame
from .checkpoint import latest_checkpoint, read_checkpoint, write_checkpoint

__all__ = [
    "atomic_write", "atomic_write_text", "write_frame", "read_frame",
    "write_checkpoint", "read_checkpoint", "latest_checkpoint",
]
