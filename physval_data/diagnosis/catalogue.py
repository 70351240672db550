"""The pluggable effect catalogue: every effect of the ``physval.effects`` entry-point group.

An effect is an instance of a :class:`~physval_data.diagnosis.contract.PhysicalEffect`
subclass (or such a subclass, instantiated without arguments), registered as::

    [project.entry-points."physval.effects"]
    my_effect = "mypackage.effects:MY_EFFECT"

physval's own effects are registered the same way by its ``pyproject.toml``. A protocol's
catalogue is every loaded effect listing that protocol, ordered by ``order`` then name (a
combination is named in this order). For the cantilever an effect is a
:class:`~physval_data.protocols.cantilever.effects.Effect`, whose ``apply`` says how it enters the
model,
so a plugged-in one is fitted like a built-in one; so is a bend-twist ``BendTwistEffect``, a
lateral-buckling ``LateralEffect`` or a stick-slip ``StickSlipEffect`` with an ``apply`` (each
protocol's ``catalogue`` module says what it applies to). A plugged-in effect without its
physics is listed and left out of the diagnosis with a note.

An entry point that fails to import, or is not an effect, is reported in one line naming it
(:attr:`EffectCatalogue.errors`); two effects of one protocol under one name are an error
naming both entry points.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib.metadata import entry_points

from physval_data.diagnosis.contract import PhysicalEffect
from physval_data.errors import PhysvalError

__all__ = ["ENTRY_POINT_GROUP", "EffectCatalogue", "catalogue", "effects_for", "reload"]

ENTRY_POINT_GROUP = "physval.effects"
"""The entry-point group effects register in."""


@dataclass
class EffectCatalogue:
    """Effects by protocol and name, loaded once from the entry-point group.

    Attributes
    ----------
    effects : dict
        Protocol -> {name -> effect}, in catalogue order.
    sources : dict
        (protocol, name) -> the entry point's name.
    errors : dict
        Entry-point name -> one-line reason it was left out.
    origins : dict
        (protocol, name) -> ``module:attr`` and the distribution that installed it, with its
        version (what :meth:`fingerprint` hashes).
    """

    effects: dict[str, dict[str, PhysicalEffect]] = field(default_factory=dict)
    sources: dict[tuple[str, str], str] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)
    origins: dict[tuple[str, str], str] = field(default_factory=dict)

    @classmethod
    def load(cls) -> EffectCatalogue:
        """Load every effect of :data:`ENTRY_POINT_GROUP`.

        Raises
        ------
        PhysvalError
            If two entry points register one name for one protocol.
        """
        out = cls()
        found: dict[str, list[PhysicalEffect]] = {}
        for point in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda p: p.name):
            try:
                effect = point.load()
                if isinstance(effect, type) and issubclass(effect, PhysicalEffect):
                    effect = effect()
            except Exception as exc:  # a broken plugin must not stop the built-ins
                out.errors[point.name] = f"{type(exc).__name__}: {exc}"
                continue
            missing = [a for a in ("name", "units", "description", "prior", "protocols")
                       if not hasattr(effect, a)]
            if not isinstance(effect, PhysicalEffect) or missing:
                out.errors[point.name] = ("not a physval_data.diagnosis.contract.PhysicalEffect"
                                          + (f" (lacks {', '.join(missing)})" if missing else ""))
                continue
            for protocol in effect.protocols:
                key = (protocol, effect.name)
                if key in out.sources:
                    raise PhysvalError(
                        f"effect {effect.name!r} of {protocol} is registered twice: by entry "
                        f"points {out.sources[key]!r} and {point.name!r}")
                out.sources[key] = point.name
                dist = getattr(point, "dist", None)
                out.origins[key] = (f"{point.value} from {getattr(dist, 'name', '?')} "
                                    f"{getattr(dist, 'version', '?')}")
                found.setdefault(protocol, []).append(effect)
        for protocol, effects in found.items():
            ordered = sorted(effects, key=lambda e: (getattr(e, "order", 1000), e.name))
            out.effects[protocol] = {e.name: e for e in ordered}
        return out

    def for_protocol(self, protocol: str) -> dict[str, PhysicalEffect]:
        """The catalogue of one protocol (a copy), in catalogue order."""
        return dict(self.effects.get(protocol, {}))

    def fingerprint(self, protocol: str) -> str:
        """What a stored diagnosis of ``protocol`` was fitted with: every registered effect's
        name, entry point and installing distribution with its version, and the entry points
        left out (a plug-in installed, removed or upgraded changes it)."""
        rows = sorted(f"{name}={origin}" for (p, name), origin in self.origins.items()
                      if p == protocol)
        rows += sorted(f"left out {name}: {why}" for name, why in self.errors.items())
        return "\n".join(rows)


_CATALOGUE: EffectCatalogue | None = None


def catalogue() -> EffectCatalogue:
    """The process-wide catalogue (loaded on first use)."""
    global _CATALOGUE
    if _CATALOGUE is None:
        _CATALOGUE = EffectCatalogue.load()
    return _CATALOGUE


def reload() -> EffectCatalogue:
    """Load the catalogue again (after a plugin was installed in this process)."""
    global _CATALOGUE
    _CATALOGUE = None
    return catalogue()


def effects_for(protocol: str) -> dict[str, PhysicalEffect]:
    """Every registered effect of one protocol, by name, in catalogue order."""
    return catalogue().for_protocol(protocol)
