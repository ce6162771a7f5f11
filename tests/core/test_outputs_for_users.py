"""Outputs a user reads: the particle kind in SPH files, and the size actually run in
summary.json / `mesosteel info`."""
from __future__ import annotations

import numpy as np

import mesosteel
from mesosteel.cli import main
from mesosteel.io.frames import list_outputs, read_frame


def test_sph_outputs_tell_walls_from_fluid(tmp_path):
    out = tmp_path / "dam"
    s = mesosteel.run("sph_dambreak_square", out=out, steps=1,
                      overrides={"run.output_every": 1, "run.previews": "none"}, progress=False)
    attrs = read_frame(list_outputs(out)[-1])["attributes"]
    kind, ft = attrs["kind"], attrs["fluid_type"]
    assert set(np.unique(kind)) <= {0, 1, 2, 3}
    n_fluid = int((kind == 0).sum())
    assert 0 < n_fluid < kind.size  # the box's wall particles are not fluid ...
    assert s["particles"] == kind.size
    # ... though they share the fluid's fluid_type
    assert set(np.unique(ft[kind == 1])) <= set(np.unique(ft[kind == 0])) | {-1}


def test_info_shows_the_grid_that_was_run(tmp_path, small_ch, capsys):
    small_ch["description"] = "a 24 x 20 grid"
    out = tmp_path / "run"
    mesosteel.run(small_ch, out=out, steps=10, overrides={"grid.shape": [12, 8]}, progress=False)
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "grid_shape: [12, 8]" in text
