"""`mesosteel plot`: a PNG of one output and a GIF movie over all of them."""
from __future__ import annotations

import numpy as np
from PIL import Image

import mesosteel
from mesosteel.cli import main
from mesosteel.io.frames import ParticleFrame, write_frame
from mesosteel.io.preview import write_movie


def test_plot_png_and_movie(tmp_path, small_ch):
    out = tmp_path / "run"
    mesosteel.run(small_ch, out=out, progress=False)
    assert main(["plot", str(out), "--step", "20"]) == 0
    assert (out / "previews" / "c_00000020.png").is_file()
    assert main(["plot", str(out), "--movie"]) == 0
    with Image.open(out / "c.gif") as im:
        assert im.n_frames == 4  # outputs at steps 0, 20, 40, 60
    assert main(["plot", str(out), "--field", "nope"]) == 1
    assert main(["plot", str(out), "--step", "7"]) == 1


def test_particle_movie(tmp_path):
    rng = np.random.default_rng(0)
    files = []
    for step in range(3):
        f = tmp_path / f"particles/particles_{step:08d}.h5"
        write_frame(f, ParticleFrame(rng.random((30, 2)), {"density": rng.random(30), "velocity": rng.random((30, 2))}),
                    step, 0.1 * step)
        files.append(f)
    write_movie(tmp_path / "v.gif", files, "velocity_magnitude")
    with Image.open(tmp_path / "v.gif") as im:
        assert im.n_frames == 3
