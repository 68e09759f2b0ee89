"""Validation helpers used at the public boundaries (never ``assert``)."""

from __future__ import annotations

import math
from typing import Any

from .errors import ParameterError


def _is_real(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def finite(name: str, value: Any) -> float:
    """Return ``value`` as float, or raise if it is not a finite real number."""
    if not _is_real(value) or not math.isfinite(value):
        raise ParameterError(f"`{name}` must be a finite number, got {value!r}")
    return float(value)


def positive(name: str, value: Any) -> float:
    """Return ``value`` as float, or raise unless it is finite and > 0."""
    v = finite(name, value)
    if v <= 0.0:
        raise ParameterError(f"`{name}` must be positive, got {value!r}")
    return v


def non_negative(name: str, value: Any) -> float:
    """Return ``value`` as float, or raise unless it is finite and >= 0."""
    v = finite(name, value)
    if v < 0.0:
        raise ParameterError(f"`{name}` must be non-negative, got {value!r}")
    return v


def positive_or_inf(name: str, value: Any) -> float:
    """Return ``value`` as float, or raise unless it is > 0 (``inf`` allowed)."""
    if not _is_real(value) or math.isnan(value) or value <= 0.0:
        raise ParameterError(f"`{name}` must be positive (inf allowed), got {value!r}")
    return float(value)


def one_of(name: str, value: Any, choices: tuple[str, ...]) -> str:
    """Return ``value`` unless it is not one of ``choices``."""
    if value not in choices:
        raise ParameterError(
            f"`{name}` must be one of {', '.join(map(repr, choices))}, got {value!r}"
        )
    return value


def at_most(name: str, value: float, limit: float, unit: str = "") -> float:
    """Return ``value`` unless it exceeds ``limit`` (a physical bound; ``inf`` passes if the
    field allows it): finite but absurd values would overflow the integration step."""
    if math.isfinite(value) and abs(value) > limit:
        raise ParameterError(
            f"`{name}` must be at most {limit:g}{' ' + unit if unit else ''} "
            f"(larger values are physically absurd and overflow the step), got {value!r}"
        )
    return value


def distance_pair(name: str, value: Any) -> tuple[float, float]:
    """``value`` as two positive finite distances (m), e.g. the encirclement tolerances."""
    try:
        pair = tuple(float(v) for v in value) if not isinstance(value, str) else ()
    except (TypeError, ValueError):
        pair = ()
    if len(pair) != 2 or not all(math.isfinite(v) and v > 0 for v in pair):
        raise ParameterError(f"`{name}` must be two positive distances (m), got {value!r}")
    return pair[0], pair[1]
