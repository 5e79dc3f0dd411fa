"""Packaging: the shipped data (scenarios, campaigns, plant files) are listed packages, and a
wheel builds without setuptools warnings of ours and contains them (issue 24, 3.9)."""

from __future__ import annotations

import subprocess
import sys
import tomllib
import zipfile
from fnmatch import fnmatch
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def _data_patterns(package: str) -> list[str]:
    data = CONFIG.get("package-data", {})
    return [*data.get("*", []), *data.get(package, [])]


def test_every_directory_with_package_data_is_a_listed_package():
    """setuptools warns ("Package ... is absent from the `packages` configuration") for a
    directory below a package that holds package data but is not itself listed."""
    packages, dirs = set(CONFIG["packages"]), CONFIG["package-dir"]
    listed_dirs = {ROOT / d for d in dirs.values()}
    for pkg in packages:
        base = ROOT / dirs[pkg]
        for sub in base.iterdir():
            if not sub.is_dir() or sub in listed_dirs or sub.name.startswith((".", "__")):
                continue
            data = [f.name for f in sub.iterdir() if f.is_file()
                    and any(fnmatch(f.name, pat) for pat in _data_patterns(pkg))]
            assert not data, (f"{sub.relative_to(ROOT)} holds package data {data[:3]} but "
                              f"{pkg}.{sub.name} is not in [tool.setuptools] packages")
    for must in ("vfa.sim.scenarios", "vfa.sim.campaigns", "vfa.controller.plant_data"):
        assert must in packages


def test_every_python_package_is_listed():
    """A folder of ``__init__.py`` below the four roots that is not in ``packages`` is left
    out of a wheel (an editable install still finds it)."""
    packages, dirs = set(CONFIG["packages"]), CONFIG["package-dir"]
    listed = {(ROOT / d).resolve() for p, d in dirs.items() if p in packages}
    for top in ("model", "controller", "codegen", "sim"):
        for init in (ROOT / top).rglob("__init__.py"):
            assert init.parent.resolve() in listed, (
                f"{init.parent.relative_to(ROOT)} is a package but not in [tool.setuptools] "
                "packages")


@pytest.mark.timeout(300)
def test_wheel_builds_without_our_warnings_and_ships_the_data(tmp_path):
    """A non-editable build of a copy of the tracked sources: no setuptools warning about our
    configuration, and the wheel holds the scenario, campaign and plant-data files."""
    src = tmp_path / "src"
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    for f in files:
        (src / f).parent.mkdir(parents=True, exist_ok=True)
        (src / f).write_bytes((ROOT / f).read_bytes())
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "-v", "--no-deps",
                           "-w", str(tmp_path / "dist"), str(src)],
                          capture_output=True, text=True, timeout=280)
    log = proc.stdout + proc.stderr
    if proc.returncode and "No matching distribution found for setuptools" in log:
        pytest.skip("no setuptools >= 77 reachable to build with")
    assert proc.returncode == 0, log[-3000:]
    ours = [ln for ln in log.splitlines() if ("warn" in ln.lower() or "absent from" in ln)
            and "Location 'file:" not in ln and "byte-compiling is disabled" not in ln]
    assert not ours, "\n".join(ours[:20])
    (wheel,) = (tmp_path / "dist").glob("vfa-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    for f in files:
        for d, pkg in (("sim/scenarios/", "vfa/sim/scenarios/"),
                       ("sim/campaigns/", "vfa/sim/campaigns/"),
                       ("controller/plant_data/", "vfa/controller/plant_data/")):
            if f.startswith(d):
                assert pkg + f[len(d):] in names, f"{f} missing from the wheel"
    assert any(n.startswith("vfa/sim/scenarios/") and n.endswith(".toml") for n in names)
