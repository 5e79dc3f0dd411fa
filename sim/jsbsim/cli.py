"""``vfa jsbsim linearize``: trim + bare-airframe linearization of a JSBSim aircraft.

``vfa jsbsim linearize --aircraft f16 --altitude-ft 10000 --speed-kt 400 [--axis
longitudinal|lateral|full] [--track NAME ...] [--measure NAME ...] [--actuator-order 0|1|2
--actuator-tau S --actuator-omega-n W --actuator-zeta Z] [--with-fcs] [--reference-units]
--out DIR`` writes ``DIR/PLANT.json`` (:mod:`.linearize`); every failure (unknown aircraft
or property, trim failure, a condition outside the tables, an FCS with a hidden state under
``--with-fcs``) is a one-line error, exit 2, and nothing is written.

Examples
--------
>>> import argparse
>>> p = argparse.ArgumentParser(); sub = p.add_subparsers(dest="command")
>>> register(sub)
>>> p.parse_args(["jsbsim", "linearize", "--aircraft", "f16", "--altitude-ft", "1e4",
...               "--speed-kt", "400", "--out", "o"]).axis
'longitudinal'
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from .linearize import AXES, linearize, write_plant

__all__ = ["register", "run_linearize"]


def register(subparsers: Any) -> None:
    """Add ``jsbsim`` (sub-command ``linearize``) to the ``vfa`` dispatcher."""
    j = subparsers.add_parser("jsbsim", help="JSBSim aircraft: trim and linearize into a "
                              "PLANT.json")
    sub = j.add_subparsers(dest="jsbsim_command", metavar="ACTION")
    sub.required = True
    p = sub.add_parser("linearize", help="trim (JSBSim do_trim(1)) and linearize the bare "
                       "airframe; writes DIR/PLANT.json")
    p.add_argument("--aircraft", required=True, help="JSBSim aircraft (f16, c172p, 737, ...)")
    p.add_argument("--altitude-ft", type=float, required=True)
    p.add_argument("--speed-kt", type=float, required=True, help="true airspeed (kt)")
    p.add_argument("--axis", default="longitudinal", choices=tuple(AXES))
    p.add_argument("--track", nargs="+", default=None, metavar="NAME",
                   help="tracked outputs (JSBSim properties; integral errors appended)")
    p.add_argument("--measure", nargs="+", default=None, metavar="NAME",
                   help="measured outputs y_p (JSBSim properties without a direct surface "
                        "term)")
    p.add_argument("--actuator-order", type=int, default=0, choices=(0, 1, 2),
                   help="0: surfaces are the inputs; 1, 2: a stated first- or second-order "
                        "actuator (relative degree 2, 3: rd2, rd3)")
    p.add_argument("--actuator-tau", type=float, default=0.05, help="order 1: lag (s)")
    p.add_argument("--actuator-omega-n", type=float, default=30.0,
                   help="order 2: natural frequency (rad/s)")
    p.add_argument("--actuator-zeta", type=float, default=0.7, help="order 2: damping")
    p.add_argument("--with-fcs", action="store_true",
                   help="keep the aircraft's own FCS in the plant: the inputs are the pilot "
                        "commands (fcs/elevator-cmd-norm, ...)")
    p.add_argument("--reference-units", action="store_true",
                   help="states of PLANT.json divided by reference magnitudes (u 10 fps, q "
                        "0.1 rad/s, theta 0.05 rad, ...; names <property>/<reference>)")
    p.add_argument("--out", required=True, help="output directory (writes PLANT.json)")
    p.set_defaults(func=run_linearize)


def run_linearize(args: argparse.Namespace) -> int:
    """Implementation of ``vfa jsbsim linearize``."""
    lin = linearize(args.aircraft, args.altitude_ft, args.speed_kt, axis=args.axis,
                    track=tuple(args.track or ()), measure=tuple(args.measure or ()),
                    actuator_order=args.actuator_order, actuator_tau=args.actuator_tau,
                    actuator_omega_n=args.actuator_omega_n, actuator_zeta=args.actuator_zeta,
                    with_fcs=args.with_fcs, reference_units=args.reference_units)
    path = write_plant(lin, args.out)
    t = lin.trim.properties
    eig = np.linalg.eigvals(lin.A)
    print(f"{args.aircraft} trimmed at {args.altitude_ft:g} ft, {args.speed_kt:g} kt TAS: "
          f"alpha {t['aero/alpha-deg']:.3f} deg, Mach {t['velocities/mach']:.3f}, "
          f"throttle {t.get('fcs/throttle-cmd-norm', float('nan')):.3f}, "
          + ", ".join(f"{k} {v:.4f} rad" for k, v in lin.trim.surfaces.items()))
    print(f"{lin.axis}: n = {lin.plant.n}, m = {lin.plant.m}, p = {lin.plant.p}; airframe "
          "eigenvalues " + ", ".join(f"{e.real:.4g}{e.imag:+.4g}j" for e in eig))
    print(f"wrote {path}")
    return 0
