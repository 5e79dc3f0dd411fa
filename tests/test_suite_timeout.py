"""The test suite bounds every test: a hang fails with a stack trace instead of stalling CI."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_suite_declares_a_per_test_timeout_and_its_plugin():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    timeout = meta["tool"]["pytest"]["ini_options"]["timeout"]
    assert 0 < float(timeout) <= 600  # well inside the 20 min CI budget
    assert any(d.startswith("pytest-timeout") for d in meta["project"]["optional-dependencies"]
               ["test"])


def test_a_hanging_test_fails_with_the_stack_of_the_hang(tmp_path):
    """The project's pytest configuration, with the timeout shortened, on a test that waits
    for ever: it fails within seconds and prints where it hung."""
    (tmp_path / "test_hang.py").write_text(
        "import threading\n\ndef test_hangs():\n    threading.Event().wait()\n")
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-c", str(ROOT / "pyproject.toml"), "--rootdir",
         str(tmp_path), "-p", "no:cacheprovider", "-o", "timeout=2", str(tmp_path)],
        capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode != 0
    assert "Timeout" in proc.stdout and "test_hang.py" in proc.stdout
    assert "threading.Event().wait()" in proc.stdout or "in wait" in proc.stdout
