"""The README cannot drift from the product: its example commands run, its links resolve.

Commands are the ``vfa ...`` lines of README.md's fenced code blocks (a leading step number
``N.`` and a trailing comment - two or more spaces, then anything - left out) and its inline
code spans that start with ``vfa``, in document order. Each is one of:

* a **synopsis** - it has ``[``, ``|``, ``...`` or a placeholder in capitals (``DIR``,
  ``GRID.json``, ``N``), or no argument at all: ``vfa CMD [SUB] --help`` must succeed and list
  every ``--option`` the synopsis names;
* **expensive** - ``demo``, ``campaign``, ``sweep``, ``tables``, ``trim-grid``, ``flex``,
  ``analyze sweep`` and ``codegen`` of the gain tables (minutes, or the output of one of
  those): checked as a synopsis; ``make demo`` / ``make test`` / ``make reproduce`` / ``make
  bench`` are not run here (``make test`` is CI itself);
* a **template** - ``<case>``/``<kind>``: an example once for every ``run/<case>_<kind>``
  another command of the README reads;
* an **example** - run as written in one scratch directory, in README order (later commands
  read what earlier ones wrote), made short by three rules: ``vfa sim`` gets ``--t-final 2``,
  ``--backend compiled`` becomes ``--backend python`` (the backends run the same CasADi
  Functions; their agreement is tested in tests/sim and tests/codegen), ``--at T`` becomes
  ``--at 1``. A path of the repository (``controller/plant_data/...``) is passed absolute.
  The files the "your own aircraft" walk says to write (``P.json``, ``S.toml``) are written
  by :func:`workdir` as its steps 1 and 3 describe.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from vfa.controller.plants.actuated import actuated_plant
from vfa.sim.cli import COMMANDS

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
SUBCOMMANDS = {c for cmds in COMMANDS.values() for c in cmds}
EXPENSIVE = {"demo", "campaign", "sweep", "tables", "trim-grid", "flex"}
PLACEHOLDER = re.compile(r"^[A-Z][A-Z0-9_]+(\.\w+)?$|^[A-Z]$")
# the examples build on each other's run directories (one module-scoped work directory):
# under pytest-xdist they all go to one worker (`make test`: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("readme")
RUN_DIR = re.compile(r"^run/([\w.-]+?)_(baseline|rd\d|rd)$")


def _commands(text: str) -> list[str]:
    """The ``vfa`` commands of ``text`` in document order (module docstring)."""
    found: list[tuple[int, str]] = []
    fenced = list(re.finditer(r"^```[^\n]*\n(.*?)^```", text, re.S | re.M))
    for block in fenced:
        offset = block.start(1)
        for line in block.group(1).splitlines(keepends=True):
            cmd = re.sub(r"^\s*\d+\.\s+", "", line.rstrip("\n"))
            cmd = re.split(r"\s{2,}|\s#", cmd.strip(), maxsplit=1)[0]
            if cmd.startswith("vfa "):
                found.append((offset, cmd))
            offset += len(line)
    outside = text
    for block in fenced:  # blank the fenced blocks, keep the offsets
        outside = (outside[:block.start()] + " " * (block.end() - block.start())
                   + outside[block.end():])
    for m in re.finditer(r"`([^`]+)`", outside):
        cmd = " ".join(m.group(1).split())
        if cmd.startswith("vfa "):
            found.append((m.start(), cmd))
    out: list[str] = []
    for _, cmd in sorted(found):
        if cmd not in out:
            out.append(cmd)
    return out


def _kind(cmd: str) -> str:
    """``synopsis``, ``expensive``, ``template``, ``example`` or ``other`` (not a command
    line, e.g. the error format ``vfa CMD: error: ...``)."""
    words = cmd.split()
    if words[1] not in SUBCOMMANDS:
        return "other"
    if "<case>" in cmd or "<kind>" in cmd:
        return "template"
    if (len(words) == 2 or any(t in cmd for t in ("[", "|", "...", "<"))
            or any(PLACEHOLDER.match(w) for w in words[2:])
            or (words[1:3] == ["analyze", "run"] and len(words) == 3)):
        return "synopsis"
    if (words[1] in EXPENSIVE or words[1:3] == ["analyze", "sweep"]
            or (words[1] == "codegen" and "--design" not in words)):
        return "expensive"
    return "example"


def _instances(template: str, commands: list[str]) -> list[str]:
    """The template run once for every ``run/<case>_<kind>`` one of ``commands`` reads."""
    runs = sorted({w for c in commands for w in c.split() if RUN_DIR.match(w)})
    return [template.replace("<case>", RUN_DIR.match(r).group(1))
            .replace("<kind>", RUN_DIR.match(r).group(2)) for r in runs]


COMMANDS_IN_README = _commands(README.read_text(encoding="utf-8"))
EXAMPLES = [job for c in COMMANDS_IN_README if _kind(c) in ("example", "template")
            for job in (_instances(c, COMMANDS_IN_README) if _kind(c) == "template" else [c])]
SYNOPSES = [c for c in COMMANDS_IN_README if _kind(c) in ("synopsis", "expensive")]


def _vfa(args: list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-m", "vfa.sim.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


def _short(cmd: str) -> list[str]:
    """The example as run here (the three rules of the module docstring)."""
    words = cmd.split()[1:]
    out: list[str] = []
    for i, w in enumerate(words):
        prev = words[i - 1] if i else ""
        if prev == "--backend" and w == "compiled":
            w = "python"
        elif prev == "--at":
            w = "1"
        elif (ROOT / w).is_file():
            w = str(ROOT / w)
        out.append(w)
    if out[0] == "sim" and "--t-final" not in out:
        out += ["--t-final", "2"]
    return out


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """The scratch directory of the examples, with the walk's P.json (step 1: a plant of the
    class (2.2) in the augmented form (4.5)) and S.toml (step 3: ``[plant] kind = "linear",
    file = "P.json"`` and its commands)."""
    d = tmp_path_factory.mktemp("readme")
    plant = actuated_plant([[-0.5, 1.0, 0.0], [-2.0, -0.8, 0.5], [0.0, 0.0, -1.5]],
                           [[0.0, 0.2], [1.5, 0.3], [0.2, 1.0]],
                           [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                           [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], order=0,
                           state_names=["x1", "x2", "x3"], output_names=["r1", "r2"],
                           tracked_names=["a", "b"], input_names=["u1", "u2"],
                           name="my aircraft")
    (d / "P.json").write_text(json.dumps(plant.to_dict()))
    (d / "S.toml").write_text('name = "my-aircraft"\nt_final = 20.0\n[plant]\nkind = "linear"\n'
                              'file = "P.json"\n[commands.a]\nsteps = [[1.0, 0.5]]\n'
                              '[commands.b]\nsteps = [[1.5, -0.3]]\n')
    return d


def test_the_readme_has_examples_of_every_kind():
    """The parser is not vacuous: the walk, the thesis-figure setup and the synopses of the
    command table are all found and classified."""
    assert "vfa design rd1 --plant P.json --out D.json" in EXAMPLES
    template = [c for c in COMMANDS_IN_README if _kind(c) == "template"]
    assert template and _instances(template[0], COMMANDS_IN_README), \
        "a template without a command that reads its output"
    assert ("vfa sim fig6-1b --controller rd3 --backend compiled --out run/fig6-1b_rd3"
            in EXAMPLES)
    assert any(c.startswith("vfa analyze snapshot run/") for c in EXAMPLES)
    assert "vfa sweep --out sw" in SYNOPSES and "vfa demo --out DIR" in SYNOPSES
    assert _kind("vfa CMD: error: ...") == "other"
    assert _short("vfa sim fig4-5b --controller rd1 --backend compiled --out r") == \
        ["sim", "fig4-5b", "--controller", "rd1", "--backend", "python", "--out", "r",
         "--t-final", "2"]


@pytest.mark.parametrize("cmd", EXAMPLES)
def test_readme_example_runs(cmd, workdir):
    res = _vfa(_short(cmd), workdir)
    assert res.returncode == 0, f"{cmd}\n{res.stderr[-2000:]}"


@pytest.mark.parametrize("cmd", SYNOPSES)
def test_readme_synopsis_matches_the_cli(cmd, tmp_path):
    words = cmd.split()
    sub = words[1:3] if words[1] in ("analyze", "flex", "jsbsim") and len(words) > 2 else words[1:2]
    res = _vfa([*sub, "--help"], tmp_path, timeout=120)
    assert res.returncode == 0, f"{cmd}: {' '.join(sub)} --help failed\n{res.stderr[-2000:]}"
    flags = set(re.findall(r"--[a-z][\w-]*", cmd))
    missing = [f for f in sorted(flags) if f not in res.stdout]
    assert not missing, f"{cmd}: the CLI has no option {missing}"


def _markdown_files() -> list[Path]:
    skip = {".git", ".venv", "build", "out", "node_modules"}
    return sorted(p for p in ROOT.rglob("*.md") if not skip & set(p.relative_to(ROOT).parts))


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces -> ``-``."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    return re.sub(r"\s", "-", re.sub(r"[^\w\s-]", "", text))


def _anchors(path: Path) -> set[str]:
    text = re.sub(r"^```.*?^```", "", path.read_text(encoding="utf-8"), flags=re.S | re.M)
    return {_slug(m.group(1)) for m in re.finditer(r"^#+\s+(.*)$", text, re.M)}


def test_every_link_of_the_documents_resolves():
    """Every relative link of every markdown file names an existing file and, with
    ``#anchor``, one of its headings."""
    broken = []
    for md in _markdown_files():
        text = re.sub(r"^```.*?^```", "", md.read_text(encoding="utf-8"), flags=re.S | re.M)
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"^[a-z]+:", target):
                continue
            file, _, anchor = target.partition("#")
            dest = (md.parent / file).resolve() if file else md
            if not dest.exists():
                broken.append(f"{md.relative_to(ROOT)}: {target} (no such file)")
            elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
                broken.append(f"{md.relative_to(ROOT)}: {target} (no such heading)")
    assert not broken, "\n".join(broken)


def test_the_link_check_sees_a_broken_link():
    """The slug rule matches GitHub's on the headings this repository uses."""
    assert _slug("Analysis and figures (`vfa analyze`)") == "analysis-and-figures-vfa-analyze"
    assert _slug("Integrator counts (Table 6.1)") == "integrator-counts-table-61"
