"""The controller as it ships: ``vfa codegen --fmu / --target``, the plain-C demo's data,
and the tables of codegen/README.md measured in closed loop (precision, flight processors).
"""
