"""Physics: each formula once, as plain functions.  Both engines take their numbers from here."""
