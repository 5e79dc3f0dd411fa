"""vfa.controller - offline design library (thesis Steps 4.1-4.7 and chapters 5-7).

Packages by role (modules of one idea each):

- :mod:`~vfa.controller.plants` - the ``Plant`` record (class (2.2)/(4.5)), PLANT.json I/O,
  ready-made and random plants, actuated plants, sensors, the 3-wing VFA design plant
- :mod:`~vfa.controller.design` - assumptions, squaring-up (Lemma 4.2), LQR (Step 4.3),
  SPR/LTR (Steps 4.4-4.6), OBLTR, rd2, rd3, rd-r, filters, certificates, Riccati, the
  ``DESIGNS`` registry and the usable defaults of ``vfa design``
- :mod:`~vfa.controller.analysis` - margins and crossovers, gang of six, frequency analysis,
  the design summary, integrator counts (Table 6.1)
- :mod:`~vfa.controller.reduction` - balanced reduction and output selection (4.3.2)
- :mod:`~vfa.controller.runtime` - the adaptive laws as CasADi Functions (one per law)
- :mod:`~vfa.controller.tables`, :mod:`~vfa.controller.schedule` - gain tables on the trim
  grid and their schedule on eta; :mod:`~vfa.controller.errors` - typed errors
  (``AssumptionError`` names the assumption)
"""

__version__ = "0.1.0"
