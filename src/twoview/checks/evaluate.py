"""Turn a case's check specifications and measured runs into verdicts (no engine is run here)."""

from __future__ import annotations

from ..errors import InputError
from ..physics import theory
from .kinds import Check
from .measures import MEASUREMENTS, Context, NotApplicable
from .schema import CheckSpec


def _allowance(spec: CheckSpec, context: dict) -> float:
    total = 0.0
    for key, factor in spec.allowance.items():
        if key not in context:
            raise InputError(f"check {spec.name}: allowance term {key!r} is not provided by measurement "
                             f"{spec.measure}; it provides {', '.join(sorted(context))}")
        total += factor * float(context[key])
    return total


def evaluate_check(spec: CheckSpec, ctx: Context) -> tuple[list[Check], list[str]]:
    """(checks, notes of items that do not apply) of one check specification."""
    m = MEASUREMENTS[spec.measure]
    try:
        items = m.function(ctx, ctx.select(spec.runs), **spec.args)
    except NotApplicable as why:
        return [], [f"{spec.name}: not applicable ({why})"]
    if not items:
        raise InputError(f"check {spec.name}: measurement {spec.measure} measured nothing")
    checks, skipped = [], []
    for item in items:
        label = spec.label if spec.label is not None and len(items) == 1 else item.label
        name = spec.name + (f"[{label}]" if label else "")
        allowance = _allowance(spec, item.context)
        expected = spec.expected
        if spec.theory is not None:
            try:
                expected, extra = theory.evaluate(spec.theory, item.context)
            except NotApplicable as why:
                skipped.append(f"{name}: not applicable ({why})")
                continue
            except ValueError as err:
                raise InputError(f"check {spec.name}: {err}") from None
            allowance += extra
        checks.append(Check(name, item.value, expected, spec.tolerance, spec.source, kind=spec.compare,
                            allowance=allowance, note=item.note))
    return checks, skipped


def evaluate_checks(specs, ctx: Context) -> tuple[list[Check], list[str]]:
    """All checks of a case, in the case's order, and the notes of those that do not apply."""
    checks, skipped = [], []
    for spec in specs:
        c, s = evaluate_check(spec, ctx)
        checks += c
        skipped += s
    ctx.checks = checks
    return checks, skipped
