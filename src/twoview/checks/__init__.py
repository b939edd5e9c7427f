"""Validation as data: comparison kinds and verdicts, the case schema, registered measurements, evaluation."""
