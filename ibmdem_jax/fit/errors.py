"""Standard errors of fitted parameters from the Gauss-Newton Hessian.

For residuals ``r(theta)`` (shape (n,)) of ``p`` fitted physical parameters
and the loss ``L = 0.5 sum r^2``, at the optimum ``theta*``:

    J = d r / d theta (n, p)             (reverse-mode AD, ``jax.jacrev``)
    sigma^2 = sum r(theta*)^2 / (n - p)  (residual variance, n > p)
    Cov(theta*) = sigma^2 (J^T J)^-1     (Gauss-Newton: Hessian of L ~ J^T J)
    SE_i = sqrt(Cov_ii),  rho_ij = Cov_ij / (SE_i SE_j)

Assumptions: the residuals are independent Gaussian errors of equal
variance (so ``sigma^2`` estimates it and ``theta*`` is the maximum-
likelihood estimate), and the model is linear in ``theta`` over the
confidence region (the linearisation at the optimum). For a model linear in
``theta`` the formula is the exact ordinary-least-squares covariance
(e.g. Seber & Wild 1989, *Nonlinear Regression*, sec. 2.1).

``J^T J`` is inverted through the SVD of ``J`` with its columns scaled to
unit norm (parameters of different units, t_c ~ 1e-4 s and e_max ~ 1, are
then compared on equal terms): singular values below ``rcond`` times the
largest span directions the data do not constrain. Every parameter with a
component above ``NULL_COMPONENT`` along such a direction (or a zero
Jacobian column) gets an infinite standard error and is named in the
message; the others keep the pseudo-inverse covariance, which for a
parameter orthogonal to those directions is its exact covariance.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

#: A parameter is unconstrained when its weight in a null direction exceeds this.
NULL_COMPONENT = 1e-3


@dataclasses.dataclass(frozen=True)
class StandardErrors:
    """Gauss-Newton uncertainty at the optimum (module doc).

    Attributes:
        standard_error: name -> SE in the parameter's unit (``inf``: unconstrained).
        correlation: (p, p) correlation matrix, names order (``nan`` where
            a parameter is unconstrained).
        covariance: (p, p) covariance matrix (``inf`` rows/columns likewise).
        sigma2: residual variance ``sum r^2 / (n - p)``.
        rank: numerical rank of the scaled Jacobian.
        unconstrained: names of the parameters the data do not constrain.
        message: what the data do not constrain ("" when all are).
    """

    standard_error: dict
    correlation: np.ndarray
    covariance: np.ndarray
    sigma2: float
    rank: int
    unconstrained: tuple
    message: str


def jacobian(residuals, theta: dict, names) -> tuple[np.ndarray, np.ndarray]:
    """``(r, J)`` at ``theta``: residuals (n,) and ``d r / d theta[names]`` (n, p)."""
    names = tuple(names)
    fixed = {k: v for k, v in theta.items() if k not in names}

    def r_of(vec):
        return residuals({**fixed, **{n: vec[i] for i, n in enumerate(names)}})

    vec = jnp.asarray([theta[n] for n in names])
    # reverse mode: the checkpointed adjoints (resolved tier, diffrax) are reverse-only
    r, jac = jax.jit(lambda v: (r_of(v), jax.jacrev(r_of)(v)))(vec)
    return np.asarray(r, np.float64), np.asarray(jac, np.float64).reshape(len(r), len(names))


def standard_errors(r, jac, names, *, rcond: float | None = None) -> StandardErrors:
    """Gauss-Newton standard errors from residuals ``r`` (n,) and Jacobian
    ``jac`` (n, p) at the optimum (module doc). ``rcond`` defaults to
    ``10 sqrt(eps)`` of ``jac``'s dtype (1.5e-7 in float64). ``ValueError``
    unless ``n > p``."""
    names = tuple(names)
    r, jac = np.asarray(r, np.float64), np.asarray(jac, np.float64)
    n, p = jac.shape
    if n <= p:
        raise ValueError(
            f"{n} residuals cannot give standard errors of {p} parameters; need more than {p}"
        )
    if rcond is None:
        rcond = 10.0 * math.sqrt(np.finfo(np.float64).eps)
    if not (np.all(np.isfinite(jac)) and np.all(np.isfinite(r))):
        nan = np.full((p, p), np.nan)
        return StandardErrors(
            dict.fromkeys(names, math.nan), nan, nan, math.nan, 0, (), "non-finite Jacobian"
        )
    sigma2 = float(r @ r) / (n - p)
    scale = np.linalg.norm(jac, axis=0)
    free = scale == 0.0
    scale_safe = np.where(free, 1.0, scale)
    _, s, vt = np.linalg.svd(jac / scale_safe, full_matrices=False)
    keep = s > rcond * s.max() if s.max() > 0 else np.zeros_like(s, bool)
    null = vt[~keep]
    free |= np.any(np.abs(null) > NULL_COMPONENT, axis=0) if null.size else False
    v_r = vt[keep].T / s[keep]
    cov = sigma2 * (v_r @ v_r.T) / np.outer(scale_safe, scale_safe)
    cov[free, :] = np.inf
    cov[:, free] = np.inf
    se = np.sqrt(np.diag(cov))
    with np.errstate(invalid="ignore"):
        corr = cov / np.outer(se, se)
    corr[free, :] = np.nan
    corr[:, free] = np.nan
    unconstrained = tuple(nm for nm, f in zip(names, free) if f)
    message = ""
    if unconstrained:
        message = (
            f"the data do not constrain {', '.join(unconstrained)} "
            "(infinite standard error: the residuals do not change along "
            f"{'its' if len(unconstrained) == 1 else 'a combination of their'} direction)"
        )
    return StandardErrors(
        dict(zip(names, se.tolist())),
        corr,
        cov,
        sigma2,
        int(keep.sum()),
        unconstrained,
        message,
    )
