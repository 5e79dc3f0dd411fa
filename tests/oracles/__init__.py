"""Independent oracles for the tests.

``tests/oracles`` keeps the NumPy implementations of the run-time laws (baseline, rd1, rd2,
rd3 with their filters, tuners, projection and gain schedule) that were the product's Python
backend before the laws became one CasADi definition (``vfa.controller.runtime``), and a
NumPy closed-loop simulator around them (:mod:`.loop`). Tests compare the product's laws and
both backends against them; nothing outside ``tests/`` imports them.
"""
