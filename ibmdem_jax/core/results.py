"""Result codes carried through jitted runs (the diffrax ``RESULTS`` pattern)."""

from __future__ import annotations

import equinox as eqx


class RESULTS(eqx.Enumeration):
    """Why a jitted run stopped. Each member's value is its message."""

    successful = ""
    nonfinite = "a state quantity became non-finite (NaN or inf)"
    neighbor_overflow = "the neighbour list overflowed its fixed capacity"
    cg_not_converged = "the conjugate-gradient pressure solve did not reach its tolerance"
    velocity_bound = "a particle or fluid speed passed its bound (a multiple of the CFL speed)"
    overlap_bound = "a particle overlap (pair or wall) passed its bound (a fraction of R)"


#: The names of the :class:`RESULTS` members.
NAMES = (
    "successful",
    "nonfinite",
    "neighbor_overflow",
    "cg_not_converged",
    "velocity_bound",
    "overlap_bound",
)


def code_name(code) -> str:
    """Host: the attribute name of a scalar :class:`RESULTS` item (e.g. ``'nonfinite'``)."""
    for name in NAMES:
        if bool(code == getattr(RESULTS, name)):
            return name
    return "unknown"


class SimulationError(RuntimeError):
    """A run stopped early. ``last_good_state`` holds the state before the failure.

    Attributes:
        step: the rejected step (1-based, counted over the whole run).
        time: the simulated time the rejected step reached [s] (None if the
            state keeps none).
        quantity: what went wrong: a pytree path (non-finite), ``"particle
            velocity"``, ``"fluid velocity u_x"``, ``"pair overlap"``,
            ``"wall overlap"``, or ``"result"``.
        index: the place: a particle index ``(i,)``, a pair ``(i, j)``, a
            particle and wall ``(i, w)``, a grid cell ``(i, j[, k])``, or an
            array index of the pytree leaf.
        value, limit: the offending value and its bound (SI units; None for
            a non-finite value).
        code: the :class:`RESULTS` name (``"nonfinite"``, ``"velocity_bound"``...).
        member, params: in a batched run, the member index and its parameter
            set (None otherwise).
        series: the observations of the accepted steps of the phase (or None).
    """

    def __init__(
        self,
        message: str,
        *,
        step: int,
        quantity: str,
        index,
        last_good_state,
        time: float | None = None,
        value: float | None = None,
        limit: float | None = None,
        code: str = "unknown",
        member: int | None = None,
        params: dict | None = None,
    ):
        super().__init__(message)
        self.step = step
        self.quantity = quantity
        self.index = index
        self.last_good_state = last_good_state
        self.time = time
        self.value = value
        self.limit = limit
        self.code = code
        self.member = member
        self.params = params
        self.series = None

    def record(self) -> dict:
        """The diagnostics a run file stores: step, time, quantity, place, ..."""
        return {
            "message": str(self),
            "code": self.code,
            "step": int(self.step),
            "time": self.time,
            "quantity": self.quantity,
            "place": [int(i) for i in self.index],
            "value": self.value,
            "limit": self.limit,
            "member": self.member,
        }
