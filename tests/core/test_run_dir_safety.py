"""--force replaces only what a run wrote, in a folder a run created; never the working
directory or a parent of it; --out that cannot be a folder is one line."""
from __future__ import annotations

import os

import pytest

import mesosteel
from mesosteel.cli import main
from mesosteel.errors import OutputError
from mesosteel.io.rundir import MARKER


def test_force_keeps_a_project_folder_with_its_own_case_toml(tmp_path, small_ch):
    d = tmp_path / "project"
    (d / "data").mkdir(parents=True)
    (d / "case.toml").write_text('model = "cahn_hilliard"\n')
    (d / "thesis.tex").write_text("keep me")
    (d / "data" / "measured.csv").write_text("1,2\n")
    with pytest.raises(OutputError, match="not a mesosteel run directory"):
        mesosteel.run(small_ch, out=d, force=True, progress=False)
    assert (d / "thesis.tex").read_text() == "keep me"
    assert (d / "data" / "measured.csv").is_file() and (d / "case.toml").is_file()


def test_force_refuses_a_run_dir_holding_a_user_file(tmp_path, small_ch, capsys):
    out = tmp_path / "run"
    mesosteel.run(small_ch, out=out, progress=False)
    assert (out / MARKER).is_file()
    (out / "notes.txt").write_text("mine")
    (out / "fields" / "my_analysis.py").write_text("print(1)")
    with pytest.raises(OutputError, match="which a run did not write"):
        mesosteel.run(small_ch, out=out, force=True, progress=False)
    assert (out / "notes.txt").read_text() == "mine" and (out / "fields" / "my_analysis.py").is_file()
    assert len(list((out / "fields").glob("*.h5"))) == 4  # nothing deleted
    # through the CLI: one line, exit 2
    rc = main(["run", str(out / "case.toml"), "--out", str(out), "--force", "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "my_analysis.py" in err[0] and "1 more" in err[0]


def test_force_replaces_a_clean_run_dir(tmp_path, small_ch):
    out = tmp_path / "run"
    mesosteel.run(small_ch, out=out, progress=False)
    small_ch["run"]["steps"] = 20
    s = mesosteel.run(small_ch, out=out, force=True, progress=False)
    assert s["steps"] == 20 and len(list((out / "fields").glob("*.h5"))) == 2  # the old outputs went


@pytest.mark.parametrize("where", [".", ".."])
def test_force_never_empties_the_working_directory_or_a_parent(tmp_path, small_ch, monkeypatch, where):
    run = tmp_path / "run"
    mesosteel.run(small_ch, out=run, progress=False)
    inner = run / "fields"  # a marked run dir whose child is the working directory
    monkeypatch.chdir(run if where == "." else inner)
    target = run
    with pytest.raises(OutputError, match="current directory or a parent"):
        mesosteel.run(small_ch, out=target if where == ".." else ".", force=True, progress=False)
    assert (run / "summary.json").is_file() and (run / MARKER).is_file()


@pytest.mark.parametrize("kind", ["file", "proc", "sys"])
def test_out_that_cannot_be_a_folder(tmp_path, small_ch, kind, capsys):
    if kind == "file":
        target = tmp_path / "a_file"
        target.write_text("x")
    else:
        target = f"/{kind}/mesosteel_run_here"
        if not os.path.isdir(f"/{kind}"):
            pytest.skip(f"no /{kind} here")
    case = tmp_path / "c.toml"
    import tomli_w

    case.write_text(tomli_w.dumps(small_ch))
    rc = main(["run", str(case), "--out", str(target), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("error: --out"), err
    if kind == "file":
        assert (tmp_path / "a_file").read_text() == "x"
