"""Checks: a measured value, what was expected, how the two are compared, and the verdict.

Comparison kinds (``compare`` in a validation case):

* ``absolute``  passes when |value - expected| <= tolerance + allowance
* ``relative``  passes when |value - expected| <= tolerance * |expected| + allowance
* ``upper``     passes when value <= expected + tolerance + allowance  (an upper bound)
* ``lower``     passes when value >= expected - tolerance - allowance  (a lower bound)
* ``range``     passes when expected[0] <= value <= expected[1]

``tolerance`` is the case's number; ``allowance`` is an absolute amount that
depends on the measured item (rounding per step, a few standard deviations of a
fluctuation, a theory's own uncertainty), summed from the case's
``allowance`` table.  A value that is missing or not finite never passes.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

KINDS = ("absolute", "relative", "upper", "lower", "range")


def _finite(x) -> bool:
    """A finite real number (Python or NumPy), not a boolean."""
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_)) and math.isfinite(x)


def limits(kind: str, expected, tolerance: float, allowance: float) -> tuple[float, float]:
    """The interval [lo, hi] a value must lie in."""
    if kind == "range":
        return float(expected[0]), float(expected[1])
    e = float(expected)
    if kind == "absolute":
        width = tolerance + allowance
    elif kind == "relative":
        width = tolerance * abs(e) + allowance
    elif kind == "upper":
        return -math.inf, e + tolerance + allowance
    elif kind == "lower":
        return e - tolerance - allowance, math.inf
    else:
        raise ValueError(f"unknown comparison kind {kind!r}; accepted: {', '.join(KINDS)}")
    return e - width, e + width


def passes(kind: str, value, expected, tolerance: float = 0.0, allowance: float = 0.0) -> bool:
    """The verdict of one comparison (see the module docstring)."""
    if not _finite(value):
        return False
    exp = expected if kind == "range" else [expected]
    if not all(_finite(e) for e in exp) or not _finite(tolerance) or not _finite(allowance):
        return False
    lo, hi = limits(kind, expected, tolerance, allowance)
    return lo <= value <= hi


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def describe(kind: str, expected, tolerance: float, allowance: float) -> str:
    """The pass condition in words and numbers, e.g. '|value - 5| <= 0.1'."""
    if kind == "range":
        return f"{_fmt(expected[0])} <= value <= {_fmt(expected[1])}"
    lo, hi = limits(kind, expected, tolerance, allowance)
    if kind == "upper":
        return f"value <= {_fmt(hi)}"
    if kind == "lower":
        return f"value >= {_fmt(lo)}"
    return f"|value - {_fmt(float(expected))}| <= {_fmt(hi - float(expected))}"


def relative_deviation(kind: str, value, expected) -> float | None:
    """|value - expected| / |expected| where the value is compared with an expected value (absolute, relative) that
    is finite and not zero, else None (a bound or a range is no expected value)."""
    if kind not in ("absolute", "relative") or not _finite(value) or not _finite(expected) or expected == 0:
        return None
    return abs(value - expected) / abs(expected)


def band_used(kind: str, value, expected, tolerance: float, allowance: float) -> float | None:
    """How much of its allowed band a value uses: 0 at the expected value (the middle of a range), 1 at the limit,
    above 1 outside.  For a bound: value / limit (an upper bound above 0 on a value >= 0) or limit / value (a lower
    bound above 0); None where no such fraction is defined (a missing value, a bound at or below 0)."""
    if not _finite(value):
        return None
    try:
        lo, hi = limits(kind, expected, tolerance, allowance)
    except (TypeError, ValueError, IndexError):
        return None
    if not (math.isfinite(lo) or math.isfinite(hi)):
        return None
    if kind == "upper":
        return value / hi if hi > 0 and value >= 0 else None
    if kind == "lower":
        return lo / value if lo > 0 and value > 0 else None
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    if not (math.isfinite(mid) and half > 0):
        return None
    return abs(value - mid) / half


@dataclass
class Check:
    """One verdict; ``passed`` is computed from the other fields (see :func:`passes`)."""

    name: str
    value: float | None
    expected: float | list
    tolerance: float
    source: str
    kind: str = "absolute"
    allowance: float = 0.0
    note: str = ""
    passed: bool = False

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"unknown comparison kind {self.kind!r}; accepted: {', '.join(KINDS)}")
        self.passed = passes(self.kind, self.value, self.expected, self.tolerance, self.allowance)

    @property
    def condition(self) -> str:
        try:
            return describe(self.kind, self.expected, self.tolerance, self.allowance)
        except (TypeError, ValueError, IndexError):
            return f"{self.kind}: expected {self.expected!r}"

    def as_dict(self) -> dict:
        def plain(x):
            if isinstance(x, float) and not math.isfinite(x):
                return str(x)
            return x

        return {"name": self.name, "value": plain(self.value),
                "expected": [plain(e) for e in self.expected] if isinstance(self.expected, (list, tuple))
                else plain(self.expected),
                "compare": self.kind, "tolerance": plain(self.tolerance), "allowance": plain(self.allowance),
                "condition": self.condition, "passed": self.passed, "source": self.source, "note": self.note,
                "relative_deviation": relative_deviation(self.kind, self.value, self.expected),
                "band_used": band_used(self.kind, self.value, self.expected, self.tolerance, self.allowance)}


def report_record(scene: str, checks: list[Check], **extra) -> dict:
    """The verdict of a whole validation: passed only if there is at least one check and every check passed."""
    return {"scene": scene, "passed": bool(checks) and all(c.passed for c in checks),
            "n_checks": len(checks), "n_failed": sum(not c.passed for c in checks),
            "checks": [c.as_dict() for c in checks], **extra}
