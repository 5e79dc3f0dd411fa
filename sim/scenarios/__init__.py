"""Scenarios: the TOML schema and the shipped files, commands, disturbances, true actuators,
the flight envelope, random plants.
"""
