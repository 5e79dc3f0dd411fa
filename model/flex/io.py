"""``model.json``: the trim and exact linearization of an N-panel model, with provenance.

The document is ``{"meta": {...}, "model": {...}}``:

* ``meta``: format, parameters, trim rule, code version, ``content_hash`` (sha256 of the
  canonical JSON of ``model``, checked on loading);
* ``model``: ``state_names``, ``input_names``, ``output_names`` (the candidate sensors),
  ``A, B, C, D`` (the design model: ``B = B0``, ``D = D0``), the control-rate and
  -acceleration terms ``B1, B2, D1, D2`` and the gust input ``Bd`` (the evaluation model),
  ``groups`` (input group weights) and ``trim`` (``x0, u0, tau0, values, residual``).

Examples
--------
>>> import tempfile, os
>>> from vfa.model.flex import build_flex_model, vulture_parameters, standard_groups, trim_flex
>>> m = build_flex_model(vulture_parameters(7))
>>> tp = trim_flex(m, 34.6, 66000.0, groups=standard_groups(m.layout))
>>> path = write_model_json(os.path.join(tempfile.mkdtemp(), "model.json"), m, tp)
>>> load_model_json(path)["model"]["A"].shape
(24, 24)
"""

from __future__ import annotations

import os

import numpy as np
from vfa.model.provenance import (
    code_version,
    content_hash,
    read_json,
    verify_content_hash,
    write_json_atomic,
)

from .linearize import FlexLinearization, linearize_flex
from .model import FlexModel
from .trim import FlexTrim

__all__ = ["FORMAT", "model_document", "write_model_json", "load_model_json"]

FORMAT = "vfa-flex-model/1"
_MATRICES = ("A", "B", "C", "D", "B1", "B2", "D1", "D2", "Bd")


def _lists(a: np.ndarray) -> list:
    return np.asarray(a, dtype=float).tolist()


def model_document(m: FlexModel, tp: FlexTrim, lin: FlexLinearization | None = None) -> dict:
    """The JSON document of the module docstring."""
    lin = linearize_flex(m, tp) if lin is None else lin
    body = {
        "state_names": list(m.state_names), "input_names": list(m.input_names),
        "output_names": list(m.sensor_names),
        "A": _lists(lin.A), "B": _lists(lin.B0), "C": _lists(lin.C), "D": _lists(lin.D0),
        "B1": _lists(lin.B1), "B2": _lists(lin.B2), "D1": _lists(lin.D1), "D2": _lists(lin.D2),
        "Bd": _lists(lin.Bd), "groups": {k: _lists(v) for k, v in tp.groups.items()},
        "trim": tp.to_dict(),
    }
    meta = {"format": FORMAT, "parameters": m.params.as_dict(), "n_states": m.n_x,
            "n_inputs": m.n_u, "n_outputs": len(m.sensor_names),
            "description": "x' = A x + B u + B1 u' + B2 u'' + Bd d, y = C x + D u + D1 u' + "
                           "D2 u'' about the trim (deviation variables); design model: A, B, C, D",
            "code_version": code_version("vfa.model.flex"), "content_hash": content_hash(body)}
    return {"meta": meta, "model": body}


def write_model_json(path: str | os.PathLike, m: FlexModel, tp: FlexTrim,
                     lin: FlexLinearization | None = None):
    """Write :func:`model_document` atomically; returns the path."""
    return write_json_atomic(path, model_document(m, tp, lin))


def load_model_json(path: str | os.PathLike) -> dict:
    """Read and verify a ``model.json``; matrices become numpy arrays."""
    doc = read_json(path, "flex model")
    if not isinstance(doc, dict) or doc.get("meta", {}).get("format") != FORMAT:
        raise ValueError(f"{path}: not a {FORMAT} document")
    verify_content_hash(doc["meta"], doc["model"], path, "flex model")
    body = dict(doc["model"])
    for k in _MATRICES:
        body[k] = np.array(body[k], dtype=float)
    return {"meta": doc["meta"], "model": body}
