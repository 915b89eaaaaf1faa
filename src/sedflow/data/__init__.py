"""Packaged reference data (Table I of Pilotti 1998)."""
