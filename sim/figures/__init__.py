"""Figures of runs and designs (Agg): the common style, run and frequency figures, the
saving layer.
"""
