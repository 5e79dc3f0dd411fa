"""Plant data: the plant record, ready-made and random plants, actuated plants, sensors, the
3-wing VFA design plant, python-control exports.
"""
