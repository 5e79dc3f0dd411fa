"""Driving an FMI 2 co-simulation FMU of a controller from the tests (fmpy's FMU2Slave):
instantiate one, and step it on recorded inputs (``tests/`` is on ``sys.path``,
tests/conftest.py)."""

from __future__ import annotations

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def slave2(path, name, log=None):
    """An instantiated FMU2Slave of the FMU ``path`` (``log``: an object whose ``cb`` are
    the FMI 2 callbacks) and its variables' value references by name."""
    md = read_model_description(str(path))
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s.instantiate(callbacks=log.cb if log else None)
    return s, {v.name: v.valueReference for v in md.modelVariables}


def run2(s, vr, law, U, h, n, start=True):
    """``u`` of the first ``n`` communication steps of ``h`` driven by the rows of ``U``
    (measurements, commands, scheduling variable: set inputs, read u, doStep); ``start``:
    set up and initialize first."""
    if start:
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
    ins = [vr[f"y.{k}"] for k in law.y_names] + [vr[f"zcmd.{k}"] for k in law.z_names] + [
        vr["sched.eta"]]
    outs = [vr[f"u.{k}"] for k in law.u_names]
    rows = []
    for k in range(n):
        s.setReal(ins, list(U[k]))
        rows.append(s.getReal(outs))
        s.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
    return np.array(rows)
