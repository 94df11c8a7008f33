"""Scene registry: named, parameterised scenes behind the ``ibmdem`` CLI.

A :class:`SceneSpec` lists its parameters (:class:`Param`, SI units), a
``build(params) -> Scene`` function and a ``run(scene, params, progress) ->
RunResult`` function. ``--set KEY=VALUE`` overrides are parsed and validated
here, so every scene reports bad input the same way.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from ..core.validate import check_choice, check_range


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

    def validate(self, value):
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

    def describe(self) -> str:
        rng = ""
        if self.choices is not None:
            rng = "{" + "|".join(map(str, self.choices)) + "}"
        elif self.lo is not None or self.hi is not None:
            lo = "-inf" if self.lo is None else f"{self.lo:g}"
            hi = "inf" if self.hi is None else f"{self.hi:g}"
            left = "(" if (self.lo_open or self.lo is None) else "["
            right = ")" if (self.hi_open or self.hi is None) else "]"
            rng = f"{left}{lo}, {hi}{right}"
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
    """

    metrics: dict
    steps: int
    series: dict = dataclasses.field(default_factory=dict)
    fields: dict = dataclasses.field(default_factory=dict)
    attrs: dict = dataclasses.field(default_factory=dict)
    figures: dict = dataclasses.field(default_factory=dict)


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

    def resolve(self, overrides: dict[str, str] | None = None, **values) -> dict:
        """Defaults updated by string ``overrides`` (CLI) and typed ``values``."""
        params = {p.name: p.default for p in self.params}
        for key, text in (overrides or {}).items():
            if key not in params:
                raise UnknownParameter(key)
            params[key] = self.param(key).parse(text)
        for key, value in values.items():
            if key not in params:
                raise UnknownParameter(key)
            params[key] = self.param(key).validate(value)
        return params


#: Parameters shared by many scenes.
DTYPE = Param(
    "dtype", "float64", "-", "floating-point precision", str, choices=("float32", "float64")
)
SOLVER = Param("solver", "fft", "-", "pressure solver", str, choices=("fft", "cg"))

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
