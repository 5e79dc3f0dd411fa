"""vfa.sim.flex: the large-model workflow of thesis 4.3.2 on the N-panel aircraft.

Stages (:mod:`.workflow`): model -> reduction -> output selection -> rd1 design and
certificate -> full-order analysis -> bank-to-turn closed loop on the full-order evaluation
model (:mod:`.closed_loop`); the ``vfa flex`` commands (:mod:`.cli`); the scaling benchmark
(:mod:`.bench`). See ``sim/flex/README.md``.
"""
