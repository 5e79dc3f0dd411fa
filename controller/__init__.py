"""vfa.controller - offline design library (thesis Steps 4.1-4.7 and helpers).

Modules (one idea each):

- :mod:`~vfa.controller.errors` - typed errors (``AssumptionError`` names the assumption)
- :mod:`~vfa.controller.plant` - the ``Plant`` record (class (2.2)/(4.5)), PLANT.json I/O
- :mod:`~vfa.controller.plants` - ready-made plants (thesis (4.43)/(4.44))
- :mod:`~vfa.controller.assumptions` - controllability, relative degree, transmission zeros
- :mod:`~vfa.controller.squaring_up` - Lemma 4.2 / Appendix C Case I and Case II
- :mod:`~vfa.controller.lqr` - baseline LQR (Step 4.3) and LTR observer
- :mod:`~vfa.controller.spr` - SPR/LTR relative-degree-one design (Steps 4.4-4.6)
- :mod:`~vfa.controller.obltr` - OBLTR comparison design (4.35)-(4.39)
- :mod:`~vfa.controller.certificates` - KYP/SPR certificate check
- :mod:`~vfa.controller.margins`, :mod:`~vfa.controller.analysis` - loop gains, margins
- :mod:`~vfa.controller.designs` - ``DESIGNS`` registry: ``design_lqr``, ``design_rd1``, ...
"""

__version__ = "0.1.0"
