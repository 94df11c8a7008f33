"""Scene registry: named, parameterised scenes behind the ``ibmdem`` CLI.

A :class:`SceneSpec` lists its parameters (:class:`Param`, SI units), a
``build(params) -> Scene`` function and a ``run(scene, params, progress) ->
RunResult`` function. ``--set KEY=VALUE`` overrides (strings) and the typed
values of the Python API (:func:`ibmdem_jax.run`) are parsed, type-checked and
validated here, so every scene reports bad input the same way.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from ..core.validate import check_choice, check_range
from ..dem.particles import LUB_FORMS


class UnknownParameter(KeyError):
    """A ``--set`` key the scene does not define."""


@dataclasses.dataclass(frozen=True)
class Param:
    """One scene parameter.

    ``kind`` is ``float``, ``int``, ``str``, ``bool`` or ``tuple`` (comma-
    separated floats). Numeric parameters are checked against ``[lo, hi]``
    (``None`` = unbounded; ``lo_open``/``hi_open`` exclude the bound), strings
    against ``choices``.
    """

    name: str
    default: Any
    unit: str
    doc: str
    kind: type = float
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple | None = None
    length: int | None = None  # for tuples

    def parse(self, text: str):
        """Parse ``text`` (from ``--set``) and validate it."""
        field = f"--set {self.name}"
        try:
            if self.kind is bool:
                low = text.strip().lower()
                if low not in ("1", "0", "true", "false", "yes", "no", "on", "off"):
                    raise ValueError
                value = low in ("1", "true", "yes", "on")
            elif self.kind is tuple:
                value = tuple(float(x) for x in text.split(","))
            elif self.kind is int:
                value = int(text)
            elif self.kind is float:
                value = float(text)
            else:
                value = text.strip()
        except ValueError:
            raise ValueError(
                f"{field} = {text!r} is not a valid {self.kind.__name__} "
                f"({self.doc}, in {self.unit})"
            ) from None
        return self.validate(value)

    def coerce(self, value):
        """``value`` as this parameter's ``kind``; ``ValueError`` naming the
        parameter when it is of another type. Python and NumPy numbers are
        converted (an int for a float, an integral float for an int); other
        array-likes (JAX arrays, tracers) pass through unchanged for float
        parameters, so a gradient can flow through them."""
        kind, name = self.kind, self.name

        def bad():
            return ValueError(
                f"{name} = {value!r} is not a valid {kind.__name__} ({self.doc}, in {self.unit})"
            )

        is_bool = isinstance(value, (bool, np.bool_))
        if kind is bool:
            if is_bool or (isinstance(value, (int, np.integer)) and value in (0, 1)):
                return bool(value)
            raise bad()
        if kind is str:
            if isinstance(value, str):
                return value
            raise bad()
        if kind is tuple:
            if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
                raise bad()
            try:
                return tuple(float(x) for x in value)
            except (TypeError, ValueError):
                raise bad() from None
        if is_bool or isinstance(value, (str, bytes)) or value is None:
            raise bad()
        if kind is int:
            if isinstance(value, (int, np.integer)):
                return int(value)
            if isinstance(value, (float, np.floating)) and float(value).is_integer():
                return int(value)
            raise bad()
        if kind is float:
            if isinstance(value, (int, float, np.integer, np.floating)):
                return float(value)
            if not hasattr(value, "__float__") and not hasattr(value, "shape"):
                raise bad()
        return value

    def validate(self, value):
        """Check ``value`` (its type, then its range or choices); returns it
        as this parameter's ``kind``."""
        value = self.coerce(value)
        field = f"{self.name}"
        if self.choices is not None:
            check_choice(field, value, self.choices)
        elif self.kind is tuple:
            if self.length is not None and len(value) != self.length:
                raise ValueError(f"{field} = {value!r} needs {self.length} comma-separated values")
            check_range(field, value, self.lo, self.hi, lo_open=self.lo_open, hi_open=self.hi_open)
        elif self.kind in (int, float):
            check_range(field, value, self.lo, self.hi, lo_open=self.lo_open, hi_open=self.hi_open)
        return value

    def range_text(self) -> str | None:
        """The allowed numeric range, e.g. ``"(0, inf)"`` (None: unbounded or a choice)."""
        if self.choices is not None or (self.lo is None and self.hi is None):
            return None
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        left = "(" if (self.lo_open or self.lo is None) else "["
        right = ")" if (self.hi_open or self.hi is None) else "]"
        return f"{left}{lo}, {hi}{right}"

    def describe(self) -> str:
        rng = self.range_text() or ""
        if self.choices is not None:
            rng = "{" + "|".join(map(str, self.choices)) + "}"
        unit = f" [{self.unit}]" if self.unit and self.unit != "-" else ""
        return f"{self.name} = {self.default!r}{unit} {rng}  {self.doc}"


@dataclasses.dataclass
class RunResult:
    """What a scene run returns.

    Attributes:
        metrics: scalar summary metrics (JSON-serialisable).
        steps: number of outer time steps taken.
        series: time series, name -> array ``(n_records, ...)`` (``"t"`` is time [s]).
        fields: final fields, name -> array (e.g. staggered velocity components).
        attrs: extra attributes for the output file (grid spacing, offsets...).
        figures: name -> ``draw(path)`` writing that figure as a PNG.
        state: the final state pytree of the run (None where the scene keeps none).
    """

    metrics: dict
    steps: int
    series: dict = dataclasses.field(default_factory=dict)
    fields: dict = dataclasses.field(default_factory=dict)
    attrs: dict = dataclasses.field(default_factory=dict)
    figures: dict = dataclasses.field(default_factory=dict)
    state: Any = None


@dataclasses.dataclass(frozen=True)
class SceneSpec:
    """A named scene.

    Attributes:
        name, doc: the CLI name and a one-line description.
        params: its :class:`Param` tuple.
        build: ``build(params) -> Scene``.
        run: ``run(scene, params, progress) -> RunResult``.
        static_keys: the parameters that set shapes or static choices; the
            members of a batch must agree on them (empty: no batches).
        observe: ``observe(state) -> dict`` of the per-step series (batches).
        metrics: ``metrics(series, params, sim) -> dict`` (batches).
        effects: ``effects(params) -> frozenset`` of effect names, where
            building the scene is costly (default: ``build(params).effects``).
    """

    name: str
    doc: str
    params: tuple
    build: Callable
    run: Callable
    static_keys: tuple = ()
    observe: Callable | None = None
    metrics: Callable | None = None
    effects: Callable | None = None

    def effect_names(self, params: dict) -> tuple:
        """Sorted names of the effects the scene calls for with ``params``."""
        names = self.effects(params) if self.effects else self.build(params).effects.names
        return tuple(sorted(names))

    @property
    def batchable(self) -> bool:
        return bool(self.static_keys) and self.observe is not None and self.metrics is not None

    def param(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise UnknownParameter(name)

    def resolve(self, overrides: dict | None = None, **values) -> dict:
        """Defaults updated by ``overrides`` and then ``values``.

        A string value is parsed as ``--set KEY=VALUE`` text (:meth:`Param.parse`),
        any other value is type-checked and validated (:meth:`Param.validate`);
        an unknown key raises :class:`UnknownParameter`.
        """
        params = {p.name: p.default for p in self.params}
        for key, value in {**(overrides or {}), **values}.items():
            if key not in params:
                raise UnknownParameter(key)
            prm = self.param(key)
            params[key] = prm.parse(value) if isinstance(value, str) else prm.validate(value)
        return params


#: Parameters shared by many scenes.
DTYPE = Param(
    "dtype", "float64", "-", "floating-point precision", str, choices=("float32", "float64")
)
#: the IBM forcing model's parameters (``coupling.forcing_models.forcing_model``)
FORCING_PARAMS = (
    Param("forcing", "penalised", "-", "IBM forcing weight", str, choices=("penalised", "paper")),
    Param(
        "indicator_width",
        1.25,
        "cells",
        "IBM indicator half-width w/dx (D/dx >= 4 w/dx)",
        float,
        0.25,
        2.5,
    ),
    Param(
        "penalty_c0", 0.3, "-", "C0 of the penalised forcing's rate", float, 0.0, None, lo_open=True
    ),
    Param(
        "penalty_advective",
        1.0,
        "-",
        "weight a of the speed in the penalised rate (nu/h^2 + a |V|/h) / C0",
        float,
        0.0,
        10.0,
    ),
)
SOLVER = Param("solver", "fft", "-", "pressure solver", str, choices=("fft", "cg"))
LUB_FORM = Param(
    "lub_form",
    "paper",
    "-",
    "eq. (6) as written ('paper') or less its value at the cut-off ('continuous')",
    str,
    choices=LUB_FORMS,
)

_REGISTRY: dict[str, SceneSpec] = {}


def register(spec: SceneSpec) -> SceneSpec:
    _REGISTRY[spec.name] = spec
    return spec


def get(name: str) -> SceneSpec:
    from . import _load_all

    _load_all()
    if name not in _REGISTRY:
        raise KeyError(name)
    return _REGISTRY[name]


def all_specs() -> list[SceneSpec]:
    from . import _load_all

    _load_all()
    return [_REGISTRY[k] for k in sorted(_REGISTRY)]
