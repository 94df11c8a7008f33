"""The scene catalogue: :func:`scenes` lists every registered scene with its
parameters (defaults in SI units, allowed ranges or choices) and the effects
it composes with its defaults. ``ibmdem scenes`` prints ``str(scenes())`` and
``ibmdem scenes --json`` prints :meth:`SceneList.as_dicts` as JSON.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any


@dataclasses.dataclass(frozen=True)
class ParamInfo:
    """One scene parameter.

    Attributes:
        name: the keyword (``ib.run(scene, name=...)``, ``--set name=...``).
        default: the default value (SI units).
        unit: its unit (``"-"``: dimensionless or a choice).
        doc: what it sets.
        kind: ``"float"``, ``"int"``, ``"str"``, ``"bool"`` or ``"tuple"``.
        range: the allowed numeric range, e.g. ``"(0, inf)"`` (None: unbounded
            or a choice).
        choices: the allowed values of a choice (None otherwise).
    """

    name: str
    default: Any
    unit: str
    doc: str
    kind: str
    range: str | None
    choices: tuple | None

    @classmethod
    def from_param(cls, p) -> ParamInfo:
        choices = tuple(p.choices) if p.choices is not None else None
        return cls(p.name, p.default, p.unit, p.doc, p.kind.__name__, p.range_text(), choices)

    def __str__(self) -> str:
        rng = self.range or ""
        if self.choices is not None:
            rng = "{" + "|".join(map(str, self.choices)) + "}"
        unit = f" [{self.unit}]" if self.unit and self.unit != "-" else ""
        return f"{self.name} = {self.default!r}{unit} {rng}  {self.doc}"


@dataclasses.dataclass(frozen=True)
class SceneInfo:
    """One scene: its ``name``, one-line ``doc``, the sorted ``effects`` it
    composes with its defaults and its ``params`` (tuple of :class:`ParamInfo`)."""

    name: str
    doc: str
    effects: tuple
    params: tuple

    def param(self, name: str) -> ParamInfo:
        for p in self.params:
            if p.name == name:
                return p
        raise ValueError(
            f"unknown parameter {name!r} for scene {self.name!r}; "
            f"valid keys: {', '.join(p.name for p in self.params)}"
        )

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    def __str__(self) -> str:
        lines = [f"{self.name}: {self.doc}", f"    effects: {', '.join(self.effects)}"]
        lines += [f"    {p}" for p in self.params]
        return "\n".join(lines)


class SceneList(list):
    """A list of :class:`SceneInfo` that prints as a readable listing."""

    def as_dicts(self) -> list[dict]:
        return [info.as_dict() for info in self]

    def to_json(self) -> str:
        return json.dumps(self.as_dicts(), indent=2, default=str)

    def __str__(self) -> str:
        return "\n\n".join(str(info) for info in self)

    __repr__ = __str__


def scenes() -> SceneList:
    """Every registered scene, sorted by name, as :class:`SceneInfo`."""
    from ..scenes import registry

    out = SceneList()
    for spec in registry.all_specs():
        params = tuple(ParamInfo.from_param(p) for p in spec.params)
        effects = spec.effect_names(spec.resolve())
        out.append(SceneInfo(spec.name, spec.doc, effects, params))
    return out
