"""The Python API (``ibmdem_jax.run``, ``sweep``, ``load``, ``scenes``) and its
one code path with the ``ibmdem`` CLI."""

import json
import subprocess
import sys

import numpy as np
import pytest

import ibmdem_jax as ib
from ibmdem_jax.cli import main
from ibmdem_jax.scenes import registry

# The cheap rebound of tests/ibm/test_batch.py: D/dx = 6 on a 12 x 42 (r, z)
# grid, 20 prescribed + 97 free steps, first contact at t ~ 0.0105 s and the
# rebound's apex before t_end; 5 DEM substeps per contact time keep it fast.
REBOUND = dict(
    geometry="axisymmetric",
    resolution=6,
    diameter=3e-3,
    rho_f=935.0,
    box=(12e-3, 12e-3, 21e-3),
    release_height=7.5e-3,
    release_velocity=0.585,
    approach_length=3e-3,
    t_end=0.03,
    steps_per_tc=5,
)
MUS = [0.02, 0.05]


@pytest.fixture(scope="module")
def single_runs():
    """One run per viscosity (``batch=False``: each member an ``ib.run``)."""
    return ib.sweep("rebound", mu=MUS, batch=False, **REBOUND)


@pytest.fixture(scope="module")
def batched():
    return ib.sweep("rebound", mu=MUS, **REBOUND)


def test_import_is_cheap():
    code = "import sys, ibmdem_jax as ib; ib.__version__; print('jax' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_run_equals_cli_summary(tmp_path):
    """ib.run and ``ibmdem run`` with the same overrides report the same
    metrics: the CLI's strings go through the same resolve, build and run."""
    r = ib.run("taylor-green", n=8, t_end=0.5)
    summary = tmp_path / "s.json"
    argv = ["run", "taylor-green", "--set", "n=8", "--set", "t_end=0.5", "--quiet"]
    assert main([*argv, "--summary", str(summary)]) == 0
    data = json.loads(summary.read_text())
    assert data["params"] == json.loads(json.dumps(r.params))
    assert data["metrics"] == r.metrics  # deterministic CPU arithmetic: bit-equal
    assert data["steps"] == r.steps and data["effects"] == list(r.effects)
    assert r.summary()["metrics"] == r.metrics and r.fields["u0"].shape == (8, 8)
    assert "taylor-green" in repr(r) and "l2_error" in repr(r)


@pytest.mark.parametrize(
    "scene, overrides, names",
    [
        ("taylor-green", {"bogus": 1}, ["bogus", "valid keys", "n, dim"]),
        ("taylor-green", {"n": 2}, ["n = 2", "[4, 1024]"]),
        ("taylor-green", {"n": 2.5}, ["n = 2.5", "int"]),
        ("taylor-green", {"n": "abc"}, ["n = 'abc'", "int"]),
        ("taylor-green", {"mu": "fast"}, ["mu", "float"]),
        ("rebound", {"geometry": 3}, ["geometry = 3", "str"]),
        ("rebound", {"geometry": "2d"}, ["geometry = '2d'", "axisymmetric"]),
        ("rebound", {"lubrication": 2}, ["lubrication = 2", "bool"]),
        ("rebound", {"box": 0.01}, ["box = 0.01", "tuple"]),
        ("rebound", {"mu": -1.0}, ["mu = -1", "(0, inf)"]),
        ("nope", {}, ["unknown scene 'nope'", "rebound"]),
    ],
)
def test_validation_errors_name_the_field(scene, overrides, names):
    with pytest.raises(ValueError) as err:
        ib.run(scene, **overrides)
    for text in names:
        assert text in str(err.value)


def test_typed_values_are_coerced():
    spec = registry.get("rebound")
    p = spec.resolve(box=[0.01, 0.01, 0.02], resolution=np.int64(6), mu=np.float32(0.5))
    assert p["box"] == (0.01, 0.01, 0.02) and type(p["resolution"]) is int
    assert type(p["mu"]) is float
    assert spec.resolve({"box": "0.01,0.01,0.02"}) == spec.resolve(box=(0.01, 0.01, 0.02))


def test_t_end_inside_the_approach_is_refused(capsys):
    """t_end must leave one free step after the approach (t_a = 3 mm /
    0.585 m/s = 5.128 ms, dt = 0.3 h / u = 0.2564 ms)."""
    from ibmdem_jax.coupling.assemble import make_simulation, natural_dt

    spec = registry.get("rebound")
    t_a, dt = 3e-3 / 0.585, 0.3 * 0.5e-3 / 0.585
    for t_end in (0.001, t_a + 0.5 * dt):  # before, and within one step of, the release
        with pytest.raises(ValueError, match=rf"t_end = {t_end:g} s .* allowed t_end >= 0.00538"):
            ib.run("rebound", **dict(REBOUND, t_end=t_end))
    p = spec.resolve(**dict(REBOUND, t_end=t_a + dt))  # the smallest allowed value
    scene = spec.build(p)
    assert natural_dt(scene) == pytest.approx(dt, rel=1e-12)
    sim = make_simulation(scene)
    assert sim.n_steps - sim.n_pre >= 1
    # the example: one line on stderr, exit 2, no traceback
    argv = ["run", "rebound", "--set", "geometry=axisymmetric", "--set", "resolution=6"]
    assert main([*argv, "--set", "t_end=0.01", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: t_end = 0.01 s") and err.count("\n") == 1
    proc = subprocess.run(
        [sys.executable, "-m", "ibmdem_jax.cli", *argv, "--set", "t_end=0.01", "--quiet"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.startswith("error: t_end = 0.01 s")


def test_sweep_members_equal_single_runs(single_runs, batched):
    """Both viscosities run at the scene's own dt (u_ref = the release speed
    for both; the viscous cap does not bind), so the batch's shared dt equals
    each single run's, with the same step count. Only XLA's batched kernels
    sum in another order: float64 round-off (~1e-16) carried through 117
    steps stays far below the 1e-9 relative tolerance."""
    assert batched.info["batched"] and not single_runs.info["batched"]
    assert batched.swept == ("mu",) and len(batched) == 2
    for b, s, mu in zip(batched, single_runs, MUS):
        assert b.params == s.params and b.params["mu"] == mu
        assert b.metrics["dt"] == s.metrics["dt"] == batched.info["dt"]
        assert b.steps == s.steps and b.effects == s.effects
        assert b.metrics.keys() == s.metrics.keys()
        for k, v in s.metrics.items():
            if isinstance(v, float):
                assert b.metrics[k] == pytest.approx(v, rel=1e-9, abs=1e-12), k
            else:
                assert b.metrics[k] == v, k
        np.testing.assert_allclose(b.series["gap"], s.series["gap"], rtol=0, atol=1e-12)
        assert b.state.dem.particles.pos.shape == s.state.dem.particles.pos.shape
    # the sweep resolves physics: the less viscous sphere rebounds more
    rows = batched.table()
    assert [r["mu"] for r in rows] == MUS and rows[0]["restitution"] > rows[1]["restitution"]


def test_save_load_round_trip(single_runs, tmp_path):
    r = single_runs[0]
    back = ib.load(r.save(tmp_path / "r.h5"))
    assert isinstance(back, ib.Result) and back.scene == "rebound"
    assert back.params == r.params and back.metrics == r.metrics and back.steps == r.steps
    assert back.series.keys() == r.series.keys()
    assert all(np.array_equal(back.series[k], r.series[k]) for k in r.series)
    assert back.attrs["dt"] == r.attrs["dt"] and back.versions["jax"] == r.versions["jax"]
    tg = ib.run("taylor-green", n=8, t_end=0.5)
    back = ib.load(tg.save(tmp_path / "tg.h5"))
    assert all(np.array_equal(back.fields[k], tg.fields[k]) for k in tg.fields)


def test_sweep_save_load_round_trip(batched, tmp_path):
    back = ib.load(batched.save(tmp_path / "sweep.h5"))
    assert isinstance(back, ib.SweepResult) and back.swept == ("mu",)
    assert back.metrics == batched.metrics and back.info["dt"] == batched.info["dt"]
    for a, b in zip(back, batched):
        assert a.params == b.params
        assert all(np.array_equal(a.series[k], b.series[k]) for k in b.series)


def test_sweep_inputs():
    with pytest.raises(ValueError, match="differ in length"):
        ib.sweep("rebound", mu=[0.1, 0.2], e_max=[0.9])
    with pytest.raises(ValueError, match="list-valued"):
        ib.sweep("rebound", mu=0.1)
    with pytest.raises(ValueError, match="mu = -1"):  # every member validated before any runs
        ib.sweep("rebound", mu=[0.1, -1.0])
    from ibmdem_jax.api.sweep import _batchable, member_values

    # one vmapped rollout unless a swept key sets shapes/statics or the tier is the ODE's
    spec = registry.get("rebound")
    sets = [spec.resolve(mu=0.1), spec.resolve(mu=0.2)]
    assert _batchable(spec, ("mu",), sets) and not _batchable(spec, ("resolution",), sets)
    assert not _batchable(spec, ("mu",), [dict(p, tier="ode") for p in sets])
    assert not _batchable(registry.get("taylor-green"), ("mu",), sets)

    swept, members = member_values({"mu": [1, 2], "e_max": [0.5, 0.6], "n": 3}, product=True)
    assert (
        swept == ("mu", "e_max")
        and len(members) == 4
        and members[-1]
        == {
            "mu": 2,
            "e_max": 0.6,
            "n": 3,
        }
    )


def test_scenes_lists_every_scene_with_units_and_ranges(capsys):
    listing = ib.scenes()
    assert [s.name for s in listing] == [s.name for s in registry.all_specs()]
    rebound = next(s for s in listing if s.name == "rebound")
    mu = rebound.param("mu")
    assert (mu.unit, mu.kind, mu.range, mu.default) == ("Pa s", "float", "(0, inf)", 0.1)
    assert rebound.param("geometry").choices == ("3d", "axisymmetric")
    assert "lubrication" in rebound.effects
    for info in listing:
        spec = registry.get(info.name)
        assert [p.name for p in info.params] == [p.name for p in spec.params]
        for p in info.params:
            prm = spec.param(p.name)
            assert p.unit == prm.unit and p.doc and p.default == prm.default
            bounded = prm.choices is None and (prm.lo is not None or prm.hi is not None)
            assert (p.range is not None) == bounded, (info.name, p.name)
    assert "mu = 0.1 [Pa s] (0, inf)" in str(listing)
    assert main(["scenes", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data == json.loads(listing.to_json())
    assert main(["scenes"]) == 0
    assert capsys.readouterr().out.strip() == str(listing).strip()


def test_plots_of_a_run_and_a_sweep(single_runs, batched, tmp_path):
    """Result.plot and SweepResult.plot draw through ibmdem_jax.plots.plot_run:
    the sphere's trajectory, the restitution against St of the sweep."""
    paths = single_runs[0].plot(tmp_path)
    assert [p.name for p in paths] == ["rebound_trajectory.png"] and paths[0].stat().st_size > 0
    paths = batched.plot(tmp_path)
    assert [p.name for p in paths] == ["rebound_restitution_vs_stokes.png"]
    assert paths[0].stat().st_size > 0
