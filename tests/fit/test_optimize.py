"""``fit``: recovery of known parameters, standard errors, bad arguments."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ibmdem_jax.fit.errors import jacobian
from ibmdem_jax.fit.optimize import fit
from ibmdem_jax.fit.transforms import Box, Positive

NAMES = ("t_c", "e_max", "eta")


@pytest.mark.parametrize(
    "method, kw", [("lbfgs", {}), ("adam", {"learning_rate": 0.05, "max_iter": 2000})]
)
def test_recovers_known_parameters_from_30_percent_off(toy, method, kw):
    TRUE, START = toy.TRUE, toy.START
    seen = []
    res = fit(
        toy.residuals(),
        START,
        NAMES,
        method=method,
        callback=lambda k, th, loss: seen.append((k, th, loss)),
        **kw,
    )
    assert res.converged, res.message
    # noise-free data: the optimum is the truth; 1e-3 relative is the brief's bar
    # (measured: lbfgs 1e-13, adam 1e-10 in 22 / 468 iterations)
    for n in NAMES:
        assert res.fitted[n] == pytest.approx(TRUE[n], rel=1e-3), n
    assert res.loss_final < 1e-12 * res.loss_initial
    assert len(res.loss_history) == res.iterations + 1 == len(seen)
    assert [s[2] for s in seen] == res.loss_history
    assert seen[0][1] == pytest.approx(START, rel=1e-12)  # the start is the first iterate
    assert res.initial == pytest.approx(START, rel=1e-12)
    assert set(res.to_json()) >= {
        "fitted",
        "initial",
        "standard_error",
        "loss_initial",
        "loss_final",
        "iterations",
        "wall_s",
    }


def test_fixed_parameters_stay_fixed(toy):
    TRUE, START = toy.TRUE, toy.START
    res = fit(toy.residuals(), {**START, "t_c": TRUE["t_c"]}, ("e_max", "eta"))
    assert res.fixed == {"t_c": TRUE["t_c"]} and set(res.fitted) == {"e_max", "eta"}
    assert res.fitted["e_max"] == pytest.approx(TRUE["e_max"], rel=1e-6)


def test_standard_errors_are_exact_for_linear_regression():
    """y = a + b x + noise: the Gauss-Newton covariance is the OLS covariance
    sigma^2 (X^T X)^-1, sigma^2 = RSS / (n - 2), exactly."""
    rng = np.random.default_rng(0)
    x = np.linspace(0.0, 1.0, 25)
    y = 2.0 + 3.0 * x + 0.1 * rng.standard_normal(x.size)
    X = np.column_stack([np.ones_like(x), x])
    beta, rss, *_ = np.linalg.lstsq(X, y, rcond=None)
    cov = rss[0] / (x.size - 2) * np.linalg.inv(X.T @ X)
    xj, yj = jnp.asarray(x), jnp.asarray(y)
    res = fit(
        lambda th: th["a"] + th["b"] * xj - yj,
        {"a": 1.0, "b": 1.0},
        ("a", "b"),
        transforms={"a": Box(-10.0, 10.0), "b": Box(-10.0, 10.0)},
        tol=1e-14,
    )
    # converged to the OLS solution to ~1e-12; the SE depends on it to 2nd order
    assert [res.fitted["a"], res.fitted["b"]] == pytest.approx(beta, rel=1e-9)
    se = np.sqrt(np.diag(cov))
    assert [res.standard_error["a"], res.standard_error["b"]] == pytest.approx(se, rel=1e-8)
    rho = cov[0, 1] / (se[0] * se[1])
    assert res.correlation[0][1] == pytest.approx(rho, rel=1e-8)
    assert res.correlation[0][0] == pytest.approx(1.0, rel=1e-12)


def test_unconstrained_parameter_has_infinite_error_and_is_named(toy):
    oscillator, START = toy.oscillator, toy.START
    t, gap = toy.samples()
    t, gap = jnp.asarray(t), jnp.asarray(gap)

    def residuals(th):  # lub_cutoff does not enter the model
        return (oscillator(t, th) - gap) / 1e-5 + 0.0 * th["lub_cutoff"]

    res = fit(residuals, {**START, "lub_cutoff": 0.5}, NAMES + ("lub_cutoff",))
    assert res.standard_error["lub_cutoff"] == np.inf
    assert "do not constrain lub_cutoff" in res.message
    assert all(np.isfinite(res.standard_error[n]) for n in NAMES)
    assert res.to_json()["standard_error"]["lub_cutoff"] is None


def test_combination_only_names_both():
    x = jnp.linspace(0.0, 1.0, 10)
    y = 2.0 * x

    def residuals(th):  # only the product t_c * eta is determined
        return th["t_c"] * th["eta"] * x - y

    free = {"eta": Positive()}  # a generic positive parameter, not the bounded roughness
    res = fit(residuals, {"t_c": 1.0, "eta": 1.0}, ("t_c", "eta"), transforms=free)
    assert res.fitted["t_c"] * res.fitted["eta"] == pytest.approx(2.0, rel=1e-8)
    assert res.standard_error == {"t_c": np.inf, "eta": np.inf}
    assert "do not constrain t_c, eta" in res.message


def test_jacobian_matches_central_differences(toy):
    """The Jacobian behind the standard errors (jacfwd) against central
    differences, step 1e-6 relative: truncation ~1e-12, rounding ~1e-10."""
    residuals, START = toy.residuals(), toy.START
    _, jac = jacobian(residuals, START, NAMES)
    for i, n in enumerate(NAMES):
        h = 1e-6 * START[n]
        up = np.asarray(residuals({**START, n: START[n] + h}))
        dn = np.asarray(residuals({**START, n: START[n] - h}))
        fd = (up - dn) / (2 * h)
        np.testing.assert_allclose(jac[:, i], fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(names=("t_c", "mu")), "'mu' has no initial value; initial holds t_c, e_max, eta"),
        (dict(names=()), "names is empty"),
        (dict(names=("eta", "eta")), "repeats a parameter"),
        (dict(names=("bogus",), initial={"bogus": 1.0}), "'bogus' has no parametrisation"),
        (dict(method="newton"), r"method = 'newton' is not allowed; choose one of \['lbfgs'"),
        (dict(start={"e_max": 1.5}), r"e_max = 1.5 is out of range; allowed \[0, 1\]"),
        (dict(start={"t_c": -1.0}), r"t_c = -1 is out of range"),
        (dict(start={"eta": float("nan")}), r"initial\['eta'\] = nan"),
        (dict(max_iter=-1), "max_iter"),
    ],
)
def test_bad_arguments(toy, kwargs, match):
    kwargs = dict(kwargs)
    start = {**toy.START, **kwargs.pop("start", {})}
    args = dict(residuals=toy.residuals(), initial=start, names=NAMES) | kwargs
    with pytest.raises(ValueError, match=match):
        fit(args.pop("residuals"), args.pop("initial"), args.pop("names"), **args)


def test_too_few_residuals_and_non_finite_start(toy):
    START = toy.START
    with pytest.raises(ValueError, match=r"residuals has shape \(2,\); expected \(n,\) with n > 2"):
        fit(lambda th: jnp.stack([th["t_c"], th["eta"]]), START, ("t_c", "eta"))
    with pytest.raises(ValueError, match="loss at the initial parameters is nan"):
        fit(lambda th: jnp.full(5, jnp.nan) * th["eta"], START, ("eta",))


def test_max_iter_stops_unconverged(toy):
    res = fit(toy.residuals(), toy.START, NAMES, method="adam", max_iter=3)
    assert not res.converged and res.iterations == 3 and "max_iter = 3" in res.message
    assert jax.numpy.isfinite(res.loss_final)


@pytest.mark.parametrize("method", ["lbfgs", "adam"])
def test_traces_do_not_grow_with_iterations(toy, method):
    """The jitted step compiles once: ``residuals`` is traced as often for 0
    iterations as for 30 (a recompiling loop would trace it every step)."""
    base = toy.residuals()
    counts = []
    for max_iter in (0, 30):
        traces = []

        def residuals(th, traces=traces):
            traces.append(1)
            return base(th)

        fit(residuals, toy.START, NAMES, method=method, max_iter=max_iter, tol=0.0)
        counts.append(len(traces))
    assert counts[0] == counts[1]


def test_non_finite_loss_stops_and_keeps_last_finite_iterate():
    """r = log(3 - a) - log(0.1) is nan for a > 3; Adam steps of 1 in log a
    from a = 1 (optimum 2.9) jump past a = 3."""
    seen = []

    def residuals(th):
        return (jnp.log(3.0 - th["eta"]) - jnp.log(0.1)) * jnp.ones(4)

    res = fit(
        residuals,
        {"eta": 1.0},
        ("eta",),
        transforms={"eta": Positive()},
        method="adam",
        learning_rate=1.0,
        callback=lambda k, th, loss: seen.append(th["eta"]),
    )
    assert not res.converged and "non-finite loss at iteration" in res.message
    assert res.fitted["eta"] == seen[-1] < 3.0 and np.isfinite(res.loss_final)
    assert res.iterations == len(res.loss_history) - 1
