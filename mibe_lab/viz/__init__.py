"""Figures and animations of recorded episodes (the paper's trajectory plots, Figs 1b, 7-9)."""
