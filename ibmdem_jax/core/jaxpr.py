"""What a traced function contains: primitive names and ``jax.named_call`` scopes.

Used to prove that a step composes only the effects its scene lists: every
physics stage runs under ``jax.named_call`` (e.g. ``pair_contact``,
``tangential_update``, ``lub_coeffs``, ``navier_stokes_ab2``), so its scope
appears in the jaxpr exactly when the stage is traced.
"""

from __future__ import annotations

import jax

try:  # jax >= 0.4.30
    from jax.extend.core import ClosedJaxpr, Jaxpr
except ImportError:  # pragma: no cover
    from jax.core import ClosedJaxpr, Jaxpr


def _sub_jaxprs(value):
    if isinstance(value, ClosedJaxpr):
        yield value.jaxpr
    elif isinstance(value, Jaxpr):
        yield value
    elif isinstance(value, (tuple, list)):
        for v in value:
            yield from _sub_jaxprs(v)


def _walk(jaxpr, prims: set, scopes: set):
    for eqn in jaxpr.eqns:
        prims.add(eqn.primitive.name)
        for sc in eqn.source_info.name_stack.stack:
            scopes.add(sc.name)
        for v in eqn.params.values():
            for sub in _sub_jaxprs(v):
                _walk(sub, prims, scopes)


def traced_names(fn, *args) -> tuple[frozenset, frozenset]:
    """``(primitives, scopes)`` of ``jax.make_jaxpr(fn)(*args)``, nested jaxprs included."""
    closed = jax.make_jaxpr(fn)(*args)
    prims: set = set()
    scopes: set = set()
    _walk(closed.jaxpr, prims, scopes)
    return frozenset(prims), frozenset(scopes)
