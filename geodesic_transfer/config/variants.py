"""The ``variants`` section of an experiment config: one metric per variant and its barrier settings.

A variant is the kinetic metric M alone, a barrier metric (M plus barrier terms for the joint
limits, the self-collision and the obstacles, each term's parameters overridable), or the
CollisionIK baseline (its weights per scene in ``weights``). Validation refuses what a barrier
would refuse, with the YAML path of the key, and settings that would have no effect.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Literal

from geodesic_transfer.baselines.collision_ik import CollisionIKWeights
from geodesic_transfer.config.checks import require
from geodesic_transfer.errors import ConfigFileError, MetricError
from geodesic_transfer.metrics.barriers import BARRIER_KINDS, make_barrier


@dataclass(frozen=True)
class TermConfig:
    """Barrier parameters of one region kind, overriding the variant's."""

    sigma: float | None = None
    lam: float | None = None
    n: int | None = None
    d0: float | None = None
    enabled: bool = True


def _barrier_params() -> dict[str, tuple[str, ...]]:
    """The config parameters of each barrier kind: its fields, less the solver's floor."""

    return {k: tuple(f.name for f in fields(cls) if f.name != "floor") for k, cls in BARRIER_KINDS.items()}


BARRIER_PARAMS = _barrier_params()


@dataclass(frozen=True)
class CollisionIKConfig(CollisionIKWeights):
    """The weights and settings of a ``collision_ik`` variant
    (:class:`~geodesic_transfer.baselines.collision_ik.CollisionIKWeights`, same fields and
    defaults)."""

    def validate(self, path: str) -> None:
        for key, problem in self.validate_values():
            raise ConfigFileError(f"{path}.{key}: {problem}")


_TERMS = ("joint_limits", "self_collision", "obstacles")  # the region kinds of a barrier variant


@dataclass(frozen=True)
class VariantConfig:
    metric: Literal["kinetic", "barrier", "collision_ik"] = "barrier"
    barrier: Literal["exp", "log", "inv", "inv_pow", "compact"] | None = None
    sigma: float = 1.0
    lam: float | None = None
    n: int | None = None
    d0: float | None = None
    form: Literal["rank_one", "isotropic", "pullback"] = "rank_one"
    direction: Literal["pinv", "gradient"] = "pinv"
    damping: float = 1e-4  # mu (m) of the pinv direction J^T (J J^T + mu^2 I)^-1 n
    # kinetic: every term b(d) u u^T / (u^T M^-1 u), a dimensionless barrier relative to M
    scale: Literal["none", "kinetic"] = "none"
    # softmin: one term per region set at the smooth minimum of its distances (temperature m)
    aggregation: Literal["sum", "softmin"] = "sum"
    temperature: float = 0.005
    joint_limits: TermConfig = field(default_factory=TermConfig)
    self_collision: TermConfig = field(default_factory=TermConfig)
    obstacles: TermConfig = field(default_factory=TermConfig)
    # another geodesic variant of the config, listed before this one: this variant's solve
    # starts from that variant's geodesics instead of the straight line (a continuation, e.g.
    # a compact-support barrier from the long-range inverse barrier's paths); solver.starts
    # then applies to the source, whose kept geodesics are this variant's one start
    initial_guess: str | None = None
    # the CollisionIK weights of this scene (metric: collision_ik only; None: the defaults)
    weights: CollisionIKConfig | None = None

    def validate(self, path: str) -> None:
        self._refuse_what_does_not_apply(path)
        if self.metric != "barrier":
            return
        require(
            self.barrier is not None,
            f"{path}.barrier",
            "a barrier variant needs barrier: exp | log | inv | inv_pow | compact.",
        )
        for where, holder in self._parameter_holders(path):
            for key in ("sigma", "lam", "d0"):  # as the barrier would refuse them, with the key's path
                value = getattr(holder, key)
                if value is not None:
                    require(
                        math.isfinite(value) and value > 0,
                        f"{where}.{key}",
                        f"must be a finite number > 0, got {value}.",
                    )
            if holder.n is not None:
                require(holder.n >= 1, f"{where}.n", f"must be an integer >= 1, got {holder.n}.")
        require(math.isfinite(self.damping) and self.damping > 0, f"{path}.damping", "must be a finite number > 0.")
        require(
            math.isfinite(self.temperature) and self.temperature > 0,
            f"{path}.temperature",
            "must be a finite number > 0 (m).",
        )
        require(
            self.scale == "none" or self.form == "rank_one",
            f"{path}.scale",
            f"scale: kinetic applies to form: rank_one only (here form: {self.form}); remove one of them.",
        )
        require(
            self.aggregation == "sum" or self.form != "pullback",
            f"{path}.aggregation",
            "aggregation: softmin needs a direction per region; use form: rank_one or isotropic.",
        )
        require(
            self.temperature == VariantConfig.temperature or self.aggregation == "softmin",
            f"{path}.temperature",
            "the temperature applies to aggregation: softmin only; remove it or set aggregation: softmin.",
        )
        require(
            any(getattr(self, term).enabled for term in _TERMS),
            path,
            "a barrier variant with every term disabled has no barrier; enable a term or use metric: kinetic.",
        )

        kind = self.barrier
        assert kind is not None  # a barrier variant names its barrier (checked above)
        for term in _TERMS:  # as build_metric makes them
            override = getattr(self, term)
            if not override.enabled:
                continue
            params = self.barrier_params(term)
            for key, barrier in (("lam", "exp"), ("d0", "compact")):  # the term's own or the variant's
                require(
                    self.barrier != barrier or key in params,
                    f"{path}.{key}",
                    f"the {barrier} barrier needs {key} > 0 (here or in {path}.{term}.{key}).",
                )
            try:
                make_barrier(kind, **params)
            except MetricError as error:
                own = any(getattr(override, k) is not None for k in BARRIER_PARAMS[kind])
                where = f"{path}.{term}" if own else path  # the term's override, or the variant's value
                raise ConfigFileError(f"{where}: {error}") from None

    def _refuse_what_does_not_apply(self, path: str) -> None:
        """A parameter set to something other than its default where it has no effect is
        refused (it would be ignored, yet recorded in the run's config.yaml): barrier
        settings on an M or CollisionIK variant, and barrier parameters the chosen barrier
        does not take. Defaults pass, so a run's own config.yaml loads again."""
        defaults = VariantConfig()
        require(
            self.weights is None or self.metric == "collision_ik",
            f"{path}.weights",
            f"CollisionIK weights do not apply to metric: {self.metric}; remove them.",
        )
        if self.metric != "barrier":
            for key in _BARRIER_SETTINGS:
                require(
                    getattr(self, key) == getattr(defaults, key),
                    f"{path}.{key}",
                    f"does not apply to metric: {self.metric} (it has no barrier); remove it.",
                )
            return
        if self.barrier is None:
            return  # validate() says what is missing
        takes = BARRIER_PARAMS[self.barrier]
        for where, holder in self._parameter_holders(path):
            for key in ("lam", "n", "d0"):
                require(
                    key in takes or getattr(holder, key) is None,
                    f"{where}.{key}",
                    f"the {self.barrier} barrier takes {', '.join(takes)} only; remove {key}.",
                )

    def _parameter_holders(self, path: str):
        """(YAML path, holder) of the barrier parameters: the variant, then each term override."""
        return [(path, self), *((f"{path}.{term}", getattr(self, term)) for term in _TERMS)]

    def barrier_params(self, term: str) -> dict:
        override = getattr(self, term)
        params: dict = {}
        if self.barrier is None:  # not a barrier variant: no parameters
            return params
        for key in BARRIER_PARAMS[self.barrier]:
            value = getattr(override, key) if getattr(override, key) is not None else getattr(self, key)
            if value is not None:
                params[key] = value
        return params


#: every field of a variant that only a barrier variant uses
_BARRIER_SETTINGS = tuple(f.name for f in fields(VariantConfig) if f.name not in ("metric", "initial_guess", "weights"))
