"""Parametrisations of the fitted contact parameters.

The optimiser works on an unconstrained real ``u``; each physical parameter
``x`` is a smooth bijection of it, so every iterate is a valid parameter:

- :class:`Positive`: ``x = exp(u)`` on ``(0, inf)`` (``t_c`` [s], ``eta``
  [-] = eta/R, ``lub_cutoff`` [-] = cut-off/R, ``mu`` [Pa s], ``rho_p``
  [kg/m^3]). Steps in ``u`` are relative changes of ``x``, so parameters of
  very different magnitudes (t_c ~ 1e-4 s, e_max ~ 1) are equally scaled.
- :class:`Box`: ``x = lo + (hi - lo) sigmoid(u)`` on ``(lo, hi)`` (``e_max``
  in (0, 1], ``lub_separation`` in [0, 1]). A start value on a bound
  (``e_max = 1``, ``lub_separation = 0``) is moved ``eps (hi - lo)`` inside,
  where the logistic is finite; its slope there, ``~eps``, is what the
  optimiser's gradient scaling (L-BFGS's first step, Adam) compensates.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from ..core.validate import check_range


class Positive(eqx.Module):
    """``x = exp(u)``, ``x`` in ``(0, inf)``."""

    def forward(self, u):
        """Unconstrained ``u`` (any shape) -> physical ``x > 0``."""
        return jnp.exp(u)

    def inverse(self, x, field: str = "value"):
        """Physical ``x > 0`` -> ``u = log(x)``; ``ValueError`` naming ``field`` otherwise."""
        check_range(field, x, 0.0, None, lo_open=True)
        return jnp.log(x)

    def describe(self) -> str:
        return "(0, inf), x = exp(u)"


class Box(eqx.Module):
    """``x = lo + (hi - lo) sigmoid(u)``, ``x`` in ``(lo, hi)``.

    Attributes:
        lo, hi: the bounds (``lo < hi``), in the parameter's unit.
        eps: a start value on a bound is moved ``eps (hi - lo)`` inside.
    """

    lo: float = eqx.field(static=True)
    hi: float = eqx.field(static=True)
    eps: float = eqx.field(static=True, default=1e-6)

    def __check_init__(self):
        if not self.lo < self.hi:
            raise ValueError(f"Box: lo = {self.lo:g} must be below hi = {self.hi:g}")
        check_range("Box.eps", self.eps, 0.0, 0.5, lo_open=True, hi_open=True)

    def forward(self, u):
        """Unconstrained ``u`` (any shape) -> physical ``x`` in ``(lo, hi)``."""
        return self.lo + (self.hi - self.lo) * jax.nn.sigmoid(u)

    def inverse(self, x, field: str = "value"):
        """Physical ``x`` in ``[lo, hi]`` -> ``u = logit((x - lo) / (hi - lo))``."""
        check_range(field, x, self.lo, self.hi)
        s = jnp.clip((jnp.asarray(x) - self.lo) / (self.hi - self.lo), self.eps, 1.0 - self.eps)
        return jnp.log(s) - jnp.log1p(-s)

    def describe(self) -> str:
        return f"[{self.lo:g}, {self.hi:g}], x = lo + (hi - lo) sigmoid(u)"


class LogBox(eqx.Module):
    """``x = exp(log lo + (log hi - log lo) sigmoid(u))``, ``x`` in ``(lo, hi)``:
    a bounded parameter spanning decades (a roughness eta/R).

    Attributes:
        lo, hi: the bounds (``0 < lo < hi``), in the parameter's unit.
        eps: a start value on a bound is moved ``eps`` of the log range inside.
    """

    lo: float = eqx.field(static=True)
    hi: float = eqx.field(static=True)
    eps: float = eqx.field(static=True, default=1e-6)

    def __check_init__(self):
        if not 0.0 < self.lo < self.hi:
            raise ValueError(f"LogBox: need 0 < lo < hi; got lo = {self.lo:g}, hi = {self.hi:g}")

    def forward(self, u):
        a, b = jnp.log(self.lo), jnp.log(self.hi)
        return jnp.exp(a + (b - a) * jax.nn.sigmoid(u))

    def inverse(self, x, field: str = "value"):
        check_range(field, x, self.lo, self.hi)
        a, b = jnp.log(self.lo), jnp.log(self.hi)
        s = jnp.clip((jnp.log(jnp.asarray(x)) - a) / (b - a), self.eps, 1.0 - self.eps)
        return jnp.log(s) - jnp.log1p(-s)

    def describe(self) -> str:
        return f"[{self.lo:g}, {self.hi:g}], log x = log lo + log(hi/lo) sigmoid(u)"


#: Parametrisation of each fittable parameter (scene keys, SI units). The
#: roughness eta/R is bounded to [1e-6, 0.1]: a film thinner than a millionth
#: of the radius, or a roughness above a tenth of it, is not a lubricated
#: contact (a fit that runs to a bound says the model misses the data).
DEFAULT_TRANSFORMS = {
    "t_c": Positive(),
    "e_max": Box(0.0, 1.0),
    "eta": LogBox(1e-6, 0.1),
    "lub_cutoff": Positive(),
    "lub_separation": Box(0.0, 1.0),
    "mu": Positive(),
    "rho_p": Positive(),
}


def resolve_transforms(names, transforms: dict | None = None) -> tuple:
    """The transform of each of ``names``: ``transforms`` first, then
    :data:`DEFAULT_TRANSFORMS`. ``ValueError`` listing the allowed names for
    any other name."""
    table = {**DEFAULT_TRANSFORMS, **(transforms or {})}
    out = []
    for name in names:
        if name not in table:
            raise ValueError(
                f"parameter {name!r} has no parametrisation; allowed: {', '.join(table)}"
            )
        out.append(table[name])
    return tuple(out)
