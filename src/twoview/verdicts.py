"""Named checks with expected values, tolerances and sources, and their verdicts."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass


@dataclass
class Check:
    """``passed`` is |value - expected| <= tolerance (a one-sided bound when ``expected`` is 0 and value >= 0)."""

    name: str
    value: float | None
    expected: float
    tolerance: float
    source: str
    passed: bool = False
    note: str = ""

    def __post_init__(self):
        v = self.value
        self.passed = bool(v is not None and math.isfinite(v) and abs(v - self.expected) <= self.tolerance)

    def as_dict(self) -> dict:
        d = asdict(self)
        for k in ("value", "expected", "tolerance"):
            if d[k] is not None and not math.isfinite(d[k]):
                d[k] = str(d[k])
        return d


def report_record(scene: str, checks: list[Check], **extra) -> dict:
    return {"scene": scene, "passed": all(c.passed for c in checks),
            "n_checks": len(checks), "n_failed": sum(not c.passed for c in checks),
            "checks": [c.as_dict() for c in checks], **extra}
