"""Adjoints of a rollout: how reverse mode stores or recomputes the steps.

A rollout is ``n`` applications of a pure ``step(state) -> state`` with an
observation after each. Reverse-mode differentiation needs the states of
every step on the way back; the strategy decides how they are obtained,
as diffrax's adjoints do for an ODE solve (the caller chooses):

- :class:`DirectAdjoint`: ``lax.scan``; every step's intermediates are
  stored. Memory O(n x step), fastest backward pass; forward mode
  (``jax.jvp``, ``jax.jacfwd``) works.
- :class:`RecursiveCheckpointAdjoint`: the checkpointed scan of equinox
  (``equinox.internal.scan(kind="checkpointed")``, the scheme behind
  ``diffrax.RecursiveCheckpointAdjoint``, Stumm & Walther 2010 online
  treeverse): ``checkpoints`` states are kept (default ~ sqrt(n)) and the
  others recomputed from the nearest checkpoint, so memory grows like
  sqrt(n) while the work grows by a small factor. Reverse mode only.
- :class:`StepCheckpointAdjoint`: ``lax.scan`` over ``jax.checkpoint(step)``:
  only the carried states are stored (O(n x state), without the step's
  intermediates) and each step is recomputed once on the way back; forward
  mode works.

Compile time is flat in ``n`` for all three (one traced step).
"""

from __future__ import annotations

import abc

import equinox as eqx
import equinox.internal as eqxi
import jax


class Adjoint(eqx.Module):
    """A way to run ``n`` steps so that they can be differentiated."""

    @abc.abstractmethod
    def scan(self, step, state, n: int, observe):
        """``(final state, stacked observations)`` after ``n`` steps."""

    @staticmethod
    def _body(step, observe):
        def body(s, _):
            s = step(s)
            return s, (observe(s) if observe is not None else None)

        return body


class DirectAdjoint(Adjoint):
    """``lax.scan``: stores every step (fast, O(n) memory, forward mode too)."""

    def scan(self, step, state, n: int, observe):
        return jax.lax.scan(self._body(step, observe), state, None, length=n)


class StepCheckpointAdjoint(Adjoint):
    """``lax.scan`` over ``jax.checkpoint(step)``: stores the carried states
    only and recomputes each step once on the way back."""

    def scan(self, step, state, n: int, observe):
        body = jax.checkpoint(self._body(step, observe))
        return jax.lax.scan(body, state, None, length=n)


class RecursiveCheckpointAdjoint(Adjoint):
    """Binomial (treeverse) checkpointing, ``equinox.internal.scan``:
    ``checkpoints`` stored states (None: ~ sqrt(n)); reverse mode only."""

    checkpoints: int | None = eqx.field(static=True, default=None)

    def __check_init__(self):
        if self.checkpoints is not None and int(self.checkpoints) < 1:
            raise ValueError(
                f"checkpoints = {self.checkpoints!r}; allowed: None or an integer >= 1"
            )

    def scan(self, step, state, n: int, observe):
        return eqxi.scan(
            self._body(step, observe),
            state,
            None,
            length=n,
            kind="checkpointed",
            checkpoints=self.checkpoints,
        )
