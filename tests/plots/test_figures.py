"""Experiment matching, the restitution and profile figures, legend placement
(no simulation: synthetic metrics and series)."""

import types

import numpy as np
import pytest

from ibmdem_jax.data import GONDRET_CASES
from ibmdem_jax.jobs import rebound_sweep
from ibmdem_jax.plots import Group, plot_run, profiles_figure, restitution_figure, style
from ibmdem_jax.plots.reference import describe_match, match_gondret
from ibmdem_jax.scenes import registry

PNG = b"\x89PNG\r\n\x1a\n"


def valid_png(path) -> bool:
    data = path.read_bytes()
    return data[:8] == PNG and len(data) > 10_000


@pytest.mark.parametrize("st", [27, 152])
def test_the_main_jobs_case_parameters_match_their_gondret_case(st):
    p = registry.get("rebound").resolve(**rebound_sweep.case_params(st, 6))
    assert match_gondret(p) == st
    experiment, text = describe_match(p)
    assert experiment.st == st and f"St = {st}" in text
    # aligned at the contact: the St = 152 record holds the approach (t < 0),
    # the St = 27 record starts within a frame after the impact
    t0 = experiment.t.min()
    assert (t0 < -0.01) if st == 152 else (0.0 <= t0 < 2e-3)
    assert experiment.t.max() > 0.04


def test_within_tolerance_matches_and_a_made_up_viscosity_matches_none():
    p = registry.get("rebound").resolve()  # the scene's defaults: the St = 27 case
    assert match_gondret(p) == 27
    assert match_gondret(dict(p, mu=0.1 * 1.01)) == 27
    assert match_gondret(dict(p, mu=0.0333)) is None
    experiment, text = describe_match(dict(p, mu=0.0333))
    assert experiment is None and text.startswith("no matching experiment")


def test_a_case_without_a_packaged_trajectory_is_named_not_dropped():
    c = GONDRET_CASES[100]
    p = dict(diameter=c["diameter"], rho_p=7800.0, rho_f=c["rho_f"], mu=c["mu"])
    experiment, text = describe_match(p)
    assert experiment is None and "St = 100" in text and "not packaged" in text


def rows(st, e, e_max=0.97):
    return [{"stokes_dry": s, "restitution": x, "e_max": e_max} for s, x in zip(st, e)]


def test_restitution_figure_counts_undefined_points(tmp_path, capsys):
    st = [10.0, 50.0, 200.0, 1000.0]
    sweep = rows(st, [0.0, 0.4, None, 0.9])
    path = restitution_figure([Group("sweep", sweep)], tmp_path / "e.png", caption="test sweep")
    assert valid_png(path)
    assert "1 of 4 in 'sweep'" in capsys.readouterr().err


def test_sweep_plot_run_and_the_jobs_plot_share_the_figure(tmp_path):
    st = np.geomspace(10, 1000, 5)
    e = 0.97 * np.exp(-35 / st)
    members = [
        types.SimpleNamespace(
            params={"lubrication": True, "e_max": 0.97, "resolution": 6, "geometry": "3d"},
            metrics=r,
        )
        for r in rows(st, e)
    ]
    (path,) = plot_run(types.SimpleNamespace(scene="rebound", members=members), tmp_path)
    assert path.name == "rebound_restitution_vs_stokes.png" and valid_png(path)
    cases = [dict(r, resolution=6) for r in rows([27.0, 152.0], [0.45, 0.8])]
    job = rebound_sweep.plot(cases, {True: rows(st, e)}, tmp_path / "job.png")
    assert valid_png(job)


def test_missing_packaged_record_stops_the_restitution_figure(tmp_path, monkeypatch):
    monkeypatch.setitem(GONDRET_CASES[152], "file", "gondret152_gone.dat")
    with pytest.raises(FileNotFoundError, match="gondret152_gone.dat"):
        restitution_figure([Group("s", rows([10.0], [0.1]))], tmp_path / "e.png")


def test_legend_goes_to_an_empty_corner_else_outside():
    fig, (ax,) = style.new_figure(1)
    x = np.linspace(0, 1, 50)
    ax.plot(x, 1 - x, label="falling line")  # fills the upper left and lower right
    ax.plot([0.95], [0.95], "o", label="point")  # and the upper right corner
    leg = style.place_legend(ax)
    assert leg._loc == 3  # lower left: the only empty corner
    fig, (ax,) = style.new_figure(1)
    for c in (0.02, 0.98):
        ax.plot([c, c], [0, 1], label=f"x = {c}")
    ax.plot(x, 0 * x + 0.5, label="across")
    leg = style.place_legend(ax)
    assert leg.get_bbox_to_anchor().x0 > ax.get_window_extent().x1  # outside, on the right


def test_inclined_plane_profiles_from_its_series(tmp_path):
    """The scene's thin figure hook and plot_run both draw through plots."""
    spec = registry.get("inclined-plane")
    p = spec.resolve(resolution=5)
    nz, n = 50, 12
    z = (np.arange(nz) + 0.5) / nz
    series = {
        "t": np.linspace(0, 1, n),
        "fluid_velocity": np.tile(0.2 * z * (2 - z), (n, 1)),
        "grain_velocity": np.tile(np.where(z < 0.3, 0.05 * z, np.nan), (n, 1)),
    }
    from ibmdem_jax.scenes.inclined_plane import profiles_figure as scene_hook

    scene_hook(series, p, tmp_path / "hook.png")
    assert valid_png(tmp_path / "hook.png")
    run = types.SimpleNamespace(
        scene="inclined-plane", params=p, metrics={}, series=series, snapshots=[]
    )
    (path,) = plot_run(run, tmp_path)
    assert path.name == "inclined-plane_profiles.png" and valid_png(path)
    assert profiles_figure(series, p, tmp_path / "direct.png").stat().st_size > 10_000
