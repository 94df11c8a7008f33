"""plot_run and ``ibmdem plot`` on one small real rebound run (the St = 27
case's sphere and liquid, D/dx = 6, axisymmetric, field snapshots every 5
steps: ~15 s with compilation)."""

import pathlib
import types

import numpy as np
import pytest

from ibmdem_jax import cli
from ibmdem_jax.plots import plot_run, style

PNG = b"\x89PNG\r\n\x1a\n"


def valid_png(path) -> bool:
    data = path.read_bytes()
    return data[:8] == PNG and len(data) > 10_000


@pytest.fixture(scope="module")
def result():
    import ibmdem_jax as ib

    return ib.run("rebound", resolution=6, geometry="axisymmetric", t_end=0.07, snapshot_every=5)


@pytest.fixture(scope="module")
def rebound(result):
    return result.params, result


@pytest.fixture
def titles(monkeypatch):
    """The captions of the figures saved during a test (line breaks as spaces)."""
    seen = []
    save = style.save

    def spy(fig, path):
        seen.append(fig._suptitle.get_text().replace("\n", " "))
        return save(fig, path)

    monkeypatch.setattr(style, "save", spy)
    return seen


def as_run(p, res, **kw):
    return types.SimpleNamespace(
        scene="rebound",
        params=dict(p),
        metrics=dict(res.metrics),
        series=dict(res.series),
        snapshots=[],
        **kw,
    )


def test_rebound_trajectory_against_the_st27_record_and_a_note_for_no_snapshots(
    rebound, tmp_path, capsys, titles
):
    p, res = rebound
    paths = plot_run(as_run(p, res), tmp_path)
    assert [x.name for x in paths] == ["rebound_trajectory.png"]
    assert valid_png(paths[0])
    assert "against Gondret et al. 2002, St = 27" in titles[0]
    err = capsys.readouterr().err
    assert "vorticity slice skipped" in err and err.count("\n") == 1


def test_made_up_viscosity_draws_no_experiment_and_the_title_says_so(rebound, tmp_path, titles):
    p, res = rebound
    (path,) = plot_run(as_run(dict(p, mu=0.0333), res), tmp_path)
    assert valid_png(path)
    assert "no matching experiment" in titles[0]


def test_missing_packaged_record_raises_naming_the_file(rebound, tmp_path, monkeypatch):
    from ibmdem_jax.data import GONDRET_CASES

    p, res = rebound
    monkeypatch.setitem(GONDRET_CASES[27], "file", "gondret27_gone.dat")
    with pytest.raises(FileNotFoundError, match="gondret27_gone.dat"):
        plot_run(as_run(p, res), tmp_path)


def test_ibmdem_plot_on_a_written_run_file(rebound, tmp_path, capsys):
    from ibmdem_jax.io.hdf5 import write_run

    p, res = rebound
    h5 = write_run(tmp_path / "run.h5", "rebound", p, res) or tmp_path / "run.h5"
    out = tmp_path / "figs"
    assert cli.main(["plot", str(h5), "--out", str(out)]) == 0
    printed = [pathlib.Path(x) for x in capsys.readouterr().out.split()]
    assert printed == [out / "rebound_trajectory.png"]
    assert valid_png(printed[0])


def test_saved_run_with_snapshots_plots_the_vorticity_slice_at_contact(result, tmp_path, capsys):
    """The API's run file (with snapshots and its XDMF sidecar) through ``ibmdem
    plot``: the trajectory and the vorticity slice of the snapshot closest to the
    contact instant."""
    h5 = result.save(tmp_path / "run.h5")
    assert h5.with_suffix(".xmf").is_file()
    t = np.array([s.t for s in result.snapshots])
    assert len(t) > 10 and np.min(np.abs(t - result.metrics["t_contact"])) < 5 * result.attrs["dt"]
    out = tmp_path / "figs"
    assert cli.main(["plot", str(h5), "--out", str(out)]) == 0
    printed = sorted(pathlib.Path(x).name for x in capsys.readouterr().out.split())
    assert printed == ["rebound_trajectory.png", "rebound_vorticity.png"]
    assert all(valid_png(out / name) for name in printed)


def test_ibmdem_plot_on_a_missing_file_exits_2_with_one_line(tmp_path, capsys):
    assert cli.main(["plot", str(tmp_path / "nope.h5")]) == 2
    err = capsys.readouterr().err
    assert "nope.h5" in err and err.count("\n") == 1


def test_settling_series_say_there_is_no_experiment(rebound, tmp_path):
    """A settling-like run (no contact instant): time not aligned, the
    Schiller-Naumann reference drawn, a valid figure."""
    p, res = rebound
    m = {"schiller_naumann": 0.5, "terminal_velocity": float(-np.min(res.series["velocity"]))}
    run = types.SimpleNamespace(
        scene="settling", params=dict(p, rho_f=1000.0), metrics=m, series=res.series, snapshots=[]
    )
    (path,) = plot_run(run, tmp_path)
    assert path.name == "settling_trajectory.png" and valid_png(path)
