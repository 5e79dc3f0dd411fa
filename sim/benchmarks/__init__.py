"""Benchmarks of the simulator layer (rows of ``make bench``).
"""
