"""Least-squares fitting of physical parameters by gradient (optax).

:func:`fit` minimises

    L(theta) = 0.5 sum_i r_i(theta)^2

over the fitted parameters ``theta`` (physical values, SI units), with
``r = residuals(theta)`` of shape (n,) a pure JAX function (weights, e.g.
``1 / sigma_i``, belong inside it). Each parameter is optimised through its
unconstrained coordinate ``u`` (:mod:`.transforms`: ``theta = exp(u)`` or a
logistic box), so every iterate is physical and the step sizes are relative.

Methods: ``"lbfgs"`` (``optax.lbfgs`` with its zoom line search; the line
search's value and gradient at the accepted point are reused by
``optax.value_and_grad_from_state``, so an iteration whose first trial step
is accepted evaluates ``residuals`` and its gradient once) and ``"adam"``
(``optax.adam(learning_rate)``, one evaluation per iteration;
``learning_rate`` may be an optax schedule). Each iteration is one jitted
step; the loop over iterations runs on the host, which records the loss
history and calls ``callback``.

Stopping, at iterate ``k`` with loss ``L_k`` and unconstrained gradient
``g_k``: converged when ``|g_k| <= tol L_0`` (scale-free: the loss carries
the residuals' units squared) or when ``|L_k - L_{k-1}| <= tol
max(L_k, L_{k-1})`` for ``PATIENCE`` consecutive iterations; otherwise after
``max_iter`` updates, or at a non-finite loss (the last finite iterate is
kept). The standard errors are those of :mod:`.errors`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp
import optax

from ..core.validate import check_choice, check_int, check_range
from .errors import jacobian, standard_errors
from .transforms import resolve_transforms

METHODS = ("lbfgs", "adam")
#: Consecutive iterations of relative loss change below ``tol`` that stop a fit.
PATIENCE = 5


def _finite_or_none(x):
    return x if math.isfinite(x) else None


@dataclasses.dataclass(frozen=True)
class FitResult:
    """Outcome of :func:`fit`.

    Attributes:
        names: the fitted parameters, in order.
        fitted, initial: name -> fitted / start value (physical, SI units).
        fixed: the parameters held fixed, name -> value.
        standard_error: name -> Gauss-Newton standard error (``inf``: the
            data do not constrain it; :mod:`.errors`).
        correlation: (p, p) correlation matrix as nested lists, names order.
        loss_initial, loss_final: ``0.5 sum r^2`` at the start and at ``fitted``.
        loss_history: the loss at every iterate, ``iterations + 1`` values.
        iterations: optimiser updates taken.
        wall_s: wall-clock time of the fit [s], compilation included.
        converged: whether a tolerance (not ``max_iter``) stopped the fit.
        message: why it stopped, and what the data leave unconstrained.
        method: ``"lbfgs"`` or ``"adam"``.
    """

    names: tuple
    fitted: dict
    initial: dict
    fixed: dict
    standard_error: dict
    correlation: list
    loss_initial: float
    loss_final: float
    loss_history: list
    iterations: int
    wall_s: float
    converged: bool
    message: str
    method: str

    def to_json(self) -> dict:
        """A JSON-ready dict of the result; non-finite numbers (an infinite
        standard error, an undefined correlation) become ``None``."""
        return {
            "fitted": dict(self.fitted),
            "initial": dict(self.initial),
            "standard_error": {k: _finite_or_none(v) for k, v in self.standard_error.items()},
            "loss_initial": self.loss_initial,
            "loss_final": self.loss_final,
            "iterations": self.iterations,
            "wall_s": self.wall_s,
            "correlation": [[_finite_or_none(v) for v in row] for row in self.correlation],
            "loss_history": list(self.loss_history),
            "converged": self.converged,
            "message": self.message,
            "method": self.method,
            "names": list(self.names),
            "fixed": dict(self.fixed),
        }


def _optimizer(method: str, learning_rate):
    if method == "lbfgs":
        return optax.lbfgs()
    return optax.adam(learning_rate)


def _check(initial: dict, names: tuple, max_iter, tol, transforms):
    if not names:
        raise ValueError("names is empty; give at least one parameter to fit")
    if len(set(names)) != len(names):
        raise ValueError(f"names = {list(names)} repeats a parameter")
    for n in names:
        if n not in initial:
            raise ValueError(
                f"parameter {n!r} has no initial value; initial holds {', '.join(initial)}"
            )
    for k, v in initial.items():
        check_range(f"initial[{k!r}]", v)
    check_int("max_iter", max_iter, 0, None)
    check_range("tol", tol, 0.0, None)
    return resolve_transforms(names, transforms)


def _strong(step, u, state):
    """``state`` with the dtypes ``step`` returns, so the jitted step keeps
    one compilation (``opt.init`` gives weakly typed scalars, updates do not)."""
    like = jax.eval_shape(step, u, state)[3]
    return jax.tree.map(lambda x, s: jnp.asarray(x, dtype=s.dtype), state, like)


def _iterate(step, u, state, physical, max_iter, tol, callback):
    """The host loop over the jitted ``step`` (module doc for the stopping
    rules). Returns ``(u, iterations, loss_history, converged, message)``."""
    u_prev, history, streak, k = u, [], 0, 0
    while True:
        value, gnorm, u_next, state_next = step(u, state)
        value, gnorm = float(value), float(gnorm)
        if not math.isfinite(value):
            if k == 0:
                raise ValueError(f"the loss at the initial parameters is {value}; check them")
            msg = f"stopped at a non-finite loss at iteration {k}; last finite iterate kept"
            return u_prev, k - 1, history, False, msg
        history.append(value)
        if callback is not None:
            callback(k, {n: float(x) for n, x in physical(u).items()}, value)
        rel_small = k > 0 and abs(history[-2] - value) <= tol * max(history[-2], value)
        streak = streak + 1 if rel_small else 0
        if gnorm <= tol * history[0]:
            return u, k, history, True, f"gradient norm {gnorm:.3g} <= tol * initial loss"
        if streak >= PATIENCE:
            return u, k, history, True, f"relative loss change <= tol for {PATIENCE} iterations"
        if k >= max_iter:
            msg = f"max_iter = {max_iter} reached (gradient norm {gnorm:.3g})"
            return u, k, history, False, msg
        u_prev, u, state, k = u, u_next, state_next, k + 1


def fit(
    residuals: Callable[[dict], jax.Array],
    initial: dict[str, float],
    names: Sequence[str],
    *,
    transforms: dict | None = None,
    method: str = "lbfgs",
    max_iter: int = 200,
    tol: float = 1e-10,
    learning_rate=1e-2,
    callback: Callable[[int, dict, float], None] | None = None,
) -> FitResult:
    """Fit ``names`` to minimise ``0.5 sum residuals(theta)^2`` (module doc).

    Args:
        residuals: ``theta -> r`` (n,), a pure JAX function of a dict of
            physical values (every key of ``initial``; scalars).
        initial: start values of all parameters [SI]; those not in ``names``
            are held fixed.
        names: the parameters to fit.
        transforms: name -> :mod:`.transforms` parametrisation, over
            :data:`~.transforms.DEFAULT_TRANSFORMS`.
        method: ``"lbfgs"`` or ``"adam"``.
        max_iter: most optimiser updates.
        tol: gradient-norm and relative-loss-change tolerance (module doc).
        learning_rate: Adam's step (float or optax schedule); unused by L-BFGS.
        callback: ``callback(iteration, theta, loss)`` after each iterate's
            loss is known (``theta``: physical values of ``names``).

    Returns:
        :class:`FitResult`. ``ValueError`` for bad arguments, residuals that
        are not (n,) with ``n > len(names)``, or a non-finite initial loss.
    """
    t0 = time.perf_counter()
    names = tuple(names)
    check_choice("method", method, METHODS)
    trans = _check(initial, names, max_iter, tol, transforms)
    fixed = {k: float(v) for k, v in initial.items() if k not in names}
    u0 = jnp.stack([tr.inverse(float(initial[n]), n) for n, tr in zip(names, trans)])
    u0 = jnp.asarray(u0, dtype=jnp.result_type(float))  # strongly typed: one compilation

    def physical(u):
        return {n: tr.forward(u[i]) for i, (n, tr) in enumerate(zip(names, trans))}

    def loss(u):
        r = residuals({**fixed, **physical(u)})
        return 0.5 * jnp.sum(r**2)

    shape = jax.eval_shape(lambda u: residuals({**fixed, **physical(u)}), u0).shape
    if len(shape) != 1 or shape[0] <= len(names):
        raise ValueError(
            f"residuals has shape {shape}; expected (n,) with n > {len(names)} "
            f"(the number of fitted parameters)"
        )

    opt = _optimizer(method, learning_rate)
    vg = optax.value_and_grad_from_state(loss) if method == "lbfgs" else None

    @jax.jit
    def step(u, state):
        if method == "lbfgs":
            value, grad = vg(u, state=state)
            updates, state = opt.update(grad, state, u, value=value, grad=grad, value_fn=loss)
        else:
            value, grad = jax.value_and_grad(loss)(u)
            updates, state = opt.update(grad, state, u)
        return value, jnp.linalg.norm(grad), optax.apply_updates(u, updates), state

    state = _strong(step, u0, opt.init(u0))
    u, k, history, converged, message = _iterate(step, u0, state, physical, max_iter, tol, callback)
    fitted = {n: float(x) for n, x in physical(u).items()}
    r, jac = jacobian(residuals, {**fixed, **fitted}, names)
    errs = standard_errors(r, jac, names)
    if errs.message:
        message = f"{message}; {errs.message}"
    return FitResult(
        names=names,
        fitted=fitted,
        initial={n: float(initial[n]) for n in names},
        fixed=fixed,
        standard_error=errs.standard_error,
        correlation=errs.correlation.tolist(),
        loss_initial=history[0],
        loss_final=history[-1],
        loss_history=history,
        iterations=k,
        wall_s=time.perf_counter() - t0,
        converged=converged,
        message=message,
        method=method,
    )
