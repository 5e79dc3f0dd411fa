"""Certified is not usable: the floor a design must meet to be flown, and the assessment.

A design is **certified** when every SPR/KYP certificate it carries verifies
(:mod:`~vfa.controller.design.certificates`); that says the adaptive error dynamics are passive,
not that the baseline loop has margins or that its poles can be integrated. A design is
**usable** when it is certified and its baseline loop (observer-based ``u = -K x_m``, the
record's ``K`` and observer gain ``L_rho`` / ``L_v`` / ``L``) meets :data:`FLOOR`:

* return-difference margins at the plant input (C.48) (Lavretsky-Wise, multi-loop: all
  inputs perturbed at once) of at least **6 dB** both ways (``GM = [lo, hi]`` with
  ``lo <= -6``, ``hi >= 6``) and **45 deg** - the gain / phase margins MIL-F-9490D
  (3.1.3.6) asks of each loop of a flight control system below its first aeroelastic
  mode, here demanded of the simultaneous (disk) margins, which bound the loop-at-a-time
  ones from below;
* an RK4 step of at least **1 ms** for the baseline closed loop
  (``eig(A - BK) U eig(A - LC)``, ``|R(lambda dt)| <= 1``,
  :func:`vfa.model.integrate.rk4_stability_limit`): a 1 kHz loop, five times finer than
  the simulator's default step (5 ms); poles faster than ~2800 rad/s are refused.

Examples
--------
>>> from vfa.controller.design.designs import DESIGNS
>>> from vfa.controller.plants.thesis_plants import thesis_plant_4_44
>>> d = DESIGNS["rd1"](thesis_plant_4_44(), Q=[1, 1, .01, .01, .01], R=10, eps=10,
...                    shift=0.2, pshift=0.0, QI=80, rho=5)
>>> u = assess(d)
>>> u.certified, u.usable, round(u.pm_deg, 1)
(True, True, 59.5)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from vfa.controller.analysis.loop_gain import lqr_loop, observer_loop
from vfa.controller.analysis.margins import input_loop_margins
from vfa.controller.design.observer_gain import observer_gain
from vfa.model.integrate import rk4_stability_limit

__all__ = ["Floor", "FLOOR", "Usability", "certificates", "certificate_failure", "assess",
           "loop_assessment", "usable_lines"]


@dataclass(frozen=True)
class Floor:
    """What a usable design meets at the plant input: classical loop-at-a-time margins
    ``|GM| >= gm_db`` both ways and ``PM >= pm_deg``; return-difference (simultaneous)
    margins ``|GM| >= disk_gm_db`` both ways and ``PM >= disk_pm_deg``; an RK4 step
    ``>= dt_min`` seconds."""

    gm_db: float = 6.0
    pm_deg: float = 45.0
    disk_gm_db: float = 6.0
    disk_pm_deg: float = 30.0
    dt_min: float = 1e-3

    def text(self) -> str:
        """``"GM >= 6 dB / PM >= 45 deg per loop, 6 dB / 30 deg simultaneous, RK4 dt >= 1 ms"``."""
        return (f"GM >= {self.gm_db:g} dB / PM >= {self.pm_deg:g} deg per loop, "
                f"{self.disk_gm_db:g} dB / {self.disk_pm_deg:g} deg simultaneous, "
                f"RK4 dt >= {self.dt_min * 1e3:g} ms")


#: The floor of ``vfa design`` (module docstring).
FLOOR = Floor()


@dataclass(frozen=True)
class Usability:
    """Assessment of a design against a :class:`Floor`.

    ``gm_db``/``pm_deg``: return-difference margins of the baseline loop at the plant input
    (the LQR loop for a record without observer); ``loop_gm_db``/``loop_pm_deg``: its
    classical loop-at-a-time margins; ``fastest``: the closed-loop eigenvalue of
    largest modulus; ``dt_max``: the largest stable RK4 step; ``shortfalls``: one phrase per
    unmet item of the floor (certificate failures included).
    """

    certified: bool
    certificate_failure: str
    gm_db: tuple[float, float]
    pm_deg: float
    loop_gm_db: tuple[float, float]
    loop_pm_deg: float
    fastest: complex
    dt_max: float
    floor: Floor
    shortfalls: tuple[str, ...]

    @property
    def usable(self) -> bool:
        """Certified and every item of the floor met."""
        return not self.shortfalls

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (recorded in ``meta.usable`` of OUT.json)."""
        return {"certified": self.certified, "usable": self.usable,
                "gm_db": list(self.gm_db), "pm_deg": self.pm_deg,
                "loop_at_a_time_gm_db": list(self.loop_gm_db),
                "loop_at_a_time_pm_deg": self.loop_pm_deg,
                "fastest_pole": [self.fastest.real, self.fastest.imag],
                "rk4_dt_max": self.dt_max, "floor": self.floor.__dict__,
                "shortfalls": list(self.shortfalls)}


def certificates(record: Any) -> list[tuple[str, Any]]:
    """``[(name, SPRCertificate), ...]`` the record carries (rd1: ``spr_L``, ``spr``,
    ``spr_uncertain``; rd2/rd3/rd/obltr: ``spr``; lqr: none)."""
    return [(k, getattr(record, k)) for k in ("spr_L", "spr", "spr_uncertain")
            if getattr(record, k, None) is not None]


def certificate_failure(record: Any) -> str:
    """``""`` when every certificate of ``record`` verifies, else the failed conditions
    (``"spr: (A - LC)^T P + P (A - LC) not negative definite (lambda_max = 0.45)"``)."""
    return "; ".join(f"{k}: {c.reason}" for k, c in certificates(record) if not c.certified)


def loop_assessment(A: Any, B: Any, C: Any, K: Any, L: Any | None,
                    floor: Floor = FLOOR) -> tuple[Any, complex, float, list[str]]:
    """Margins, fastest pole, RK4 step and the floor's shortfalls of the baseline loop
    with gains ``K``, ``L`` (``L=None``: the LQR loop, state feedback).

    Returns ``(LoopMargins, fastest, dt_max, shortfalls)``.
    """
    A, B, K = (np.asarray(x, dtype=float) for x in (A, B, K))
    if L is None:
        mg = input_loop_margins(lqr_loop(A, B, K))
        eig = np.linalg.eigvals(A - B @ K)
    else:
        C, L = np.asarray(C, dtype=float), np.asarray(L, dtype=float)
        mg = input_loop_margins(observer_loop(A, B, C, K, L))
        eig = np.concatenate([np.linalg.eigvals(A - B @ K), np.linalg.eigvals(A - L @ C)])
    fastest = complex(eig[int(np.argmax(np.abs(eig)))])
    dt_max = rk4_stability_limit(eig)
    lo, hi = mg.gm_db
    short = []
    cm = mg.classical
    if cm is not None and not (cm.gm_db[0] <= -floor.gm_db and cm.gm_db[1] >= floor.gm_db):
        short.append(f"loop-at-a-time GM [{cm.gm_db[0]:.1f}, {cm.gm_db[1]:.1f}] dB "
                     f"< {floor.gm_db:g} dB")
    if cm is not None and not cm.pm_deg >= floor.pm_deg:
        short.append(f"loop-at-a-time PM {cm.pm_deg:.1f} deg < {floor.pm_deg:g} deg")
    if not (lo <= -floor.disk_gm_db and hi >= floor.disk_gm_db):
        short.append(f"GM [{lo:.1f}, {hi:.1f}] dB < {floor.disk_gm_db:g} dB")
    if not mg.pm_deg >= floor.disk_pm_deg:
        short.append(f"PM {mg.pm_deg:.1f} deg < {floor.disk_pm_deg:g} deg")
    if np.max(eig.real) >= 0:
        short.append(f"closed loop unstable (max Re {np.max(eig.real):.3g})")
    elif not dt_max >= floor.dt_min:
        short.append(f"RK4 needs dt <= {dt_max:.2g} s < {floor.dt_min:g} s "
                     f"(pole {fastest.real:.4g}{fastest.imag:+.3g}j rad/s)")
    return mg, fastest, float(dt_max), short


def assess(record: Any, floor: Floor = FLOOR) -> Usability:
    """:class:`Usability` of a design record (module docstring)."""
    P = record.plant
    og = observer_gain(record)
    mg, fastest, dt_max, short = loop_assessment(P.A, P.B, P.C, record.K,
                                                 None if og is None else og[0], floor)
    fail = certificate_failure(record)
    if fail:
        short.insert(0, f"not certified ({fail})")
    cm = mg.classical
    return Usability(certified=not fail, certificate_failure=fail,
                     gm_db=(float(mg.gm_db[0]), float(mg.gm_db[1])), pm_deg=float(mg.pm_deg),
                     loop_gm_db=(float(cm.gm_db[0]), float(cm.gm_db[1])),
                     loop_pm_deg=float(cm.pm_deg), fastest=fastest, dt_max=dt_max,
                     floor=floor, shortfalls=tuple(short))


def usable_lines(u: Usability) -> list[str]:
    """The lines ``vfa design`` prints after the certificate summary: loop-at-a-time
    margins, the RK4 step of the whole baseline loop and the verdict against the floor."""
    lo, hi = u.loop_gm_db
    return [f"  loop-at-a-time margins at the plant input: GM [{lo:.1f}, {hi:.1f}] dB, "
            f"PM {u.loop_pm_deg:.1f} deg; closed loop: RK4 needs dt <= {u.dt_max:.2g} s",
            f"  usable: {'yes' if u.usable else 'NO'} (floor: {u.floor.text()})"]
