"""Trim, linearisation and the pitching-mode cubic: roots, Routh-Hurwitz margins, critical slope."""
