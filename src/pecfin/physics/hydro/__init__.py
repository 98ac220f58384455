"""Hydrodynamics: added mass (Eqs. 9-14, 27), blade elements (Eqs. 15-21), body forces (29-34)."""
