"""Shared pytest configuration."""

import sys
from pathlib import Path

from hypothesis import HealthCheck, settings

# the NumPy oracles (tests/oracles) are imported as the package ``oracles``
sys.path.insert(0, str(Path(__file__).resolve().parent))

# "ci" (default): derandomized, so `make test` / CI are reproducible; run
# `pytest --hypothesis-profile=explore` to search fresh random plants (more examples).
settings.register_profile(
    "ci", max_examples=30, deadline=None, derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "explore", max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("ci")
