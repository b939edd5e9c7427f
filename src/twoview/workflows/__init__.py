"""Workflows: each CLI command calls one of these."""
