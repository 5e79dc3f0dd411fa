"""What a campaign is (its identity), which directory it owns (lock), and when to refuse.

**Identity.** A campaign is the sha256 of the content hashes of all of its inputs
(:func:`campaign_inputs`):

``spec``
    :meth:`~.spec.CampaignSpec.identity` plus the runner: scenario *name*, controllers, seed,
    parameters and their laws, noise seeds, backend, campaign name. Not ``runs`` (more runs
    extend a campaign), ``timeout``, ``max_attempts``, ``regions``, comments or the path.
``scenario``
    sha256 of the bytes of the base scenario TOML, as
    :func:`vfa.sim.scenarios.scenario.load_scenario`
    reads them (a shipped name -> ``vfa.sim/scenarios/<name>.toml``, else the path); null
    when the name is no file (the synthetic test runner's ``"none"``).
``tables``
    sha256 of a gain-table file the runs use. Campaign runs design their controllers per
    reference trim (``vfa.sim.loop.controllers.build_design`` without ``tables``), so this is
    null today; it is part of the identity so that a campaign over a table file would be
    tied to its content.
``code``
    The code version: the ``vfa`` package version and ``source_sha256``, the sha256 over the
    text of every ``*.py`` file of the ``vfa`` packages (model, controller, controller/runtime,
    codegen, sim, sim/campaign), computed once per process. ``git describe`` is recorded in
    ``campaign.json`` for information only (a dirty tree's describe does not say what
    changed; outside a checkout there is none).

``DIR/campaign.json`` stores the identity and these inputs; every journal record carries the
identity (``"campaign"``). A resume refuses (:class:`~.errors.CampaignError`, CLI exit 2)
when any input changed, naming it (``scenario file fig6-1b.toml changed since the campaign
started (sha256 1a2b3c4d5e6f.. -> ...)``), when ``journal.jsonl`` exists without
``campaign.json`` (nobody can tell which campaign wrote it), and when a journal record is
malformed or carries another identity (:func:`~.journal.load_journal`). A code change alone
is accepted with ``--allow-code-change``: ``campaign.json`` then records the new identity
(``accepted``, ``history``) and earlier records stay valid; they are not recomputed.

**Lock.** :class:`DirectoryLock` takes ``fcntl.flock(LOCK_EX | LOCK_NB)`` on
``DIR/campaign.lock`` for the whole campaign (planning, runs, results); a second campaign on
the same directory fails at once. The kernel drops the lock when the process ends, however
it ends; the file stays (it holds the pid of the last owner).

Examples
--------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> with DirectoryLock(d):
...     try:
...         DirectoryLock(d).acquire()
...     except CampaignError as exc:
...         print("in use" in str(exc))
True
"""

from __future__ import annotations

import datetime as _dt
import fcntl
import hashlib
import json
import os
import subprocess
from functools import lru_cache
from importlib import resources
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from .errors import CampaignError
from .spec import CampaignSpec, sha256_of

__all__ = ["CODE_PACKAGES", "DirectoryLock", "campaign_identity", "campaign_inputs",
           "code_version", "describe_changes", "identity_of", "open_campaign_dir",
           "scenario_file", "source_sha256"]

#: Packages whose ``*.py`` text, sub-packages included, makes the code version
#: (``source_sha256``).
CODE_PACKAGES = ("vfa.model", "vfa.controller", "vfa.codegen", "vfa.sim")
META = "campaign.json"
JOURNAL = "journal.jsonl"
LOCK = "campaign.lock"


def _package_dir(pkg: str) -> Path:
    """Folder of ``pkg`` found without executing it (a half-edited module elsewhere in the
    tree must not break the hash of the campaign code)."""
    import importlib.util

    head, *rest = pkg.split(".")[1:]
    spec = importlib.util.find_spec(f"vfa.{head}")
    if spec is None or not spec.submodule_search_locations:
        raise CampaignError(f"cannot locate the source of package vfa.{head}")
    return Path(list(spec.submodule_search_locations)[0]).resolve().joinpath(*rest)


@lru_cache(maxsize=1)
def source_sha256() -> str:
    """sha256 over the ``*.py`` files of :data:`CODE_PACKAGES` and their sub-packages (once
    per process).

    Examples
    --------
    >>> len(source_sha256())
    64
    """
    h = hashlib.sha256()
    for pkg in CODE_PACKAGES:
        base = _package_dir(pkg)
        for f in sorted(base.rglob("*.py")):
            h.update(f"{pkg}/{f.relative_to(base).as_posix()}\0".encode())
            h.update(f.read_bytes())
            h.update(b"\0")
    return h.hexdigest()


def scenario_file(name: str) -> tuple[str, bytes] | None:
    """``(label, bytes)`` of the base scenario TOML that ``load_scenario(name)`` reads.

    Mirrors :func:`vfa.sim.scenarios.scenario.load_scenario`: a ``.toml`` suffix, an existing path
    or a ``/`` mean a file, anything else a shipped scenario. None when there is no such file.

    Examples
    --------
    >>> label, data = scenario_file("fig6-1b")
    >>> label, data[:6]
    ('fig6-1b.toml', b'name =')
    >>> scenario_file("none") is None
    True
    """
    path = Path(name)
    if path.suffix == ".toml" or path.exists() or "/" in name:
        return (str(path), path.read_bytes()) if path.is_file() else None
    res = resources.files("vfa.sim") / "scenarios" / f"{name}.toml"
    return (f"{name}.toml", res.read_bytes()) if res.is_file() else None


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def code_version() -> dict[str, str]:
    """The code version of a campaign.

    ``vfa`` (package version), ``source_sha256`` (sha256 over the text of every ``*.py``
    file of the vfa packages, :func:`source_sha256`) - these two are the code
    part of the campaign identity - and ``git`` (``git describe --always --dirty --tags``,
    informational, when the source is a git work tree).
    """
    try:
        v = version("vfa")
    except PackageNotFoundError:  # pragma: no cover
        v = "unknown"
    out = {"vfa": v, "source_sha256": source_sha256()}
    root = Path(__file__).resolve().parents[2]
    try:
        desc = subprocess.run(["git", "describe", "--always", "--dirty", "--tags"], cwd=root,
                              capture_output=True, text=True, timeout=10)
        if desc.returncode == 0 and desc.stdout.strip():
            out["git"] = desc.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    return out


def campaign_identity(spec: CampaignSpec, runner: str) -> str:
    """Identity of a results directory: :meth:`CampaignSpec.identity` plus the runner."""
    return sha256_of({"spec": spec.identity(), "runner": runner})


def campaign_inputs(spec: CampaignSpec, runner: str, code: dict | None = None) -> dict:
    """The hashed inputs of a campaign (see the module docstring).

    Parameters
    ----------
    spec : CampaignSpec
        The effective spec (after CLI overrides and the backend choice).
    runner : str
        ``"module:function"`` of the runs.
    code : dict, optional
        The code version (default: :func:`code_version`).
    """
    sf = scenario_file(spec.scenario)
    cv = code if code is not None else code_version()
    return {
        "spec": {"sha256": campaign_identity(spec, runner), "name": spec.name,
                 "source": spec.source},
        "scenario": {"name": spec.scenario, "file": sf[0] if sf else None,
                     "sha256": _sha(sf[1]) if sf else None},
        "tables": None,
        "code": {"vfa": cv.get("vfa"), "source_sha256": cv.get("source_sha256"),
                 "git": cv.get("git")},
    }


def identity_of(inputs: dict) -> str:
    """The campaign identity: sha256 of the input hashes (``git`` excluded).

    Examples
    --------
    >>> a = {"spec": {"sha256": "1"}, "scenario": {"sha256": None}, "tables": None,
    ...      "code": {"vfa": "0.1", "source_sha256": "s", "git": "g1"}}
    >>> b = {**a, "code": {**a["code"], "git": "g2-dirty"}}
    >>> identity_of(a) == identity_of(b)
    True
    """
    tables = inputs.get("tables")
    return sha256_of({
        "spec": inputs["spec"]["sha256"],
        "scenario": inputs["scenario"]["sha256"],
        "tables": tables["sha256"] if isinstance(tables, dict) else tables,
        "code": {k: inputs["code"].get(k) for k in ("vfa", "source_sha256")},
    })


def _short(h: Any) -> str:
    return f"{h[:12]}.." if isinstance(h, str) else "none"


def describe_changes(old: dict, new: dict) -> tuple[list[str], bool]:
    """Messages naming every input that differs, and whether the code changed.

    Examples
    --------
    >>> old = {"spec": {"sha256": "a" * 64, "name": "c"}, "scenario": {"name": "fig6-1b",
    ...        "file": "fig6-1b.toml", "sha256": "b" * 64}, "tables": None,
    ...        "code": {"vfa": "0.1.0", "source_sha256": "c" * 64}}
    >>> new = {**old, "scenario": {**old["scenario"], "sha256": "d" * 64}}
    >>> describe_changes(old, new)[0]  # doctest: +NORMALIZE_WHITESPACE
    ['scenario file fig6-1b.toml changed since the campaign started
      (sha256 bbbbbbbbbbbb.. -> dddddddddddd..)']
    """
    msgs: list[str] = []
    o, n = old.get("spec", {}), new.get("spec", {})
    if o.get("sha256") != n.get("sha256"):
        msgs.append(f"the campaign spec {n.get('name')!r} changed since the campaign started "
                    f"(sha256 {_short(o.get('sha256'))} -> {_short(n.get('sha256'))}: "
                    "scenario name, controllers, seed, parameters, noise seeds, backend or "
                    "campaign name differ)")
    o, n = old.get("scenario", {}), new.get("scenario", {})
    if o.get("sha256") != n.get("sha256") or o.get("name") != n.get("name"):
        label = Path(str(n.get("file") or o.get("file") or n.get("name"))).name
        if n.get("sha256") is None and o.get("sha256") is not None:
            msgs.append(f"scenario file {label} no longer exists (campaign started with "
                        f"sha256 {_short(o.get('sha256'))})")
        else:
            msgs.append(f"scenario file {label} changed since the campaign started "
                        f"(sha256 {_short(o.get('sha256'))} -> {_short(n.get('sha256'))})")
    ot, nt = old.get("tables"), new.get("tables")
    if ot != nt:
        oh = ot.get("sha256") if isinstance(ot, dict) else ot
        nh = nt.get("sha256") if isinstance(nt, dict) else nt
        label = (nt or ot or {}).get("file", "tables") if isinstance(nt or ot, dict) else "tables"
        msgs.append(f"tables file {Path(str(label)).name} changed since the campaign started "
                    f"(sha256 {_short(oh)} -> {_short(nh)})")
    oc, nc = old.get("code", {}), new.get("code", {})
    code = any(oc.get(k) != nc.get(k) for k in ("vfa", "source_sha256"))
    if code:
        git = (f"; git {oc.get('git')} -> {nc.get('git')}"
               if oc.get("git") or nc.get("git") else "")
        msgs.append(f"the code changed since the campaign started (vfa {oc.get('vfa')} -> "
                    f"{nc.get('vfa')}, source sha256 {_short(oc.get('source_sha256'))} -> "
                    f"{_short(nc.get('source_sha256'))}{git})")
    return msgs, code


class DirectoryLock:
    """Exclusive, non-blocking ``flock`` on ``DIR/campaign.lock`` (context manager).

    Parameters
    ----------
    out_dir : path
        The campaign directory (created if missing).
    """

    def __init__(self, out_dir: str | Path) -> None:
        self.out_dir = Path(out_dir)
        self.path = self.out_dir / LOCK
        self._fd: int | None = None

    def acquire(self) -> DirectoryLock:
        """Take the lock or raise :class:`CampaignError` at once (never waits)."""
        self.out_dir.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)  # not inherited (O_CLOEXEC)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            try:
                holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
            finally:
                os.close(fd)
            raise CampaignError(
                f"{self.out_dir} is in use by another campaign (pid {holder} holds "
                f"{self.path}); wait for it to finish or use another --out"
            ) from exc
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        """Drop the lock (the file stays)."""
        if self._fd is not None:
            try:
                fcntl.flock(self._fd, fcntl.LOCK_UN)
            finally:
                os.close(self._fd)
                self._fd = None

    def __enter__(self) -> DirectoryLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def _write_meta(path: Path, doc: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=2, sort_keys=True, default=str))
    os.replace(tmp, path)


def open_campaign_dir(out_dir: Path, identity: str, inputs: dict, spec_dict: dict, *,
                      allow_code_change: bool = False) -> tuple[bool, frozenset[str], str]:
    """Create ``campaign.json`` or check that ``out_dir`` holds this campaign.

    Call with the directory locked (:class:`DirectoryLock`).

    Parameters
    ----------
    out_dir : Path
    identity : str
        :func:`identity_of` ``inputs``.
    inputs : dict
        :func:`campaign_inputs`.
    spec_dict : dict
        The spec as recorded (``spec_meta``).
    allow_code_change : bool
        Accept a directory whose only changed input is the code version.

    Returns
    -------
    resumed : bool
        Whether the directory already held this campaign.
    accepted : frozenset of str
        Identities whose journal records belong to this campaign.
    note : str
        A warning to print ("" when none).

    Raises
    ------
    CampaignError
        A changed input, a journal without ``campaign.json``, a ``campaign.json`` that is
        unreadable or written by a vfa without input hashes.
    """
    meta = out_dir / META
    journal = out_dir / JOURNAL
    if not meta.exists():
        if journal.exists() and journal.stat().st_size > 0:
            n = sum(1 for line in journal.read_text(errors="replace").splitlines()
                    if line.strip())
            raise CampaignError(
                f"{out_dir} holds {JOURNAL} ({n} lines) but no {META}: cannot tell which "
                "campaign wrote it, so it is not adopted; use another --out (or delete "
                f"{journal} to start over)"
            )
        out_dir.mkdir(parents=True, exist_ok=True)
        _write_meta(meta, {"format": 2, "identity": identity, "accepted": [identity],
                           "inputs": inputs, "spec": spec_dict,
                           "history": [{"identity": identity, "at": _now(),
                                        "code": inputs["code"], "event": "started"}]})
        return False, frozenset({identity}), ""
    try:
        old = json.loads(meta.read_text())
    except (OSError, ValueError) as exc:
        raise CampaignError(f"{meta} is not valid JSON; remove it or use another --out") \
            from exc
    if not isinstance(old, dict) or not isinstance(old.get("inputs"), dict) \
            or not isinstance(old.get("identity"), str):
        raise CampaignError(
            f"{meta} has no input hashes (written by an older vfa, or edited): a resume "
            "cannot check what changed; use another --out"
        )
    accepted = frozenset(old.get("accepted") or [old["identity"]])
    if old["identity"] == identity:
        return True, accepted | {identity}, ""
    msgs, code = describe_changes(old["inputs"], inputs)
    if not msgs:  # same input hashes, other identity: an older identity rule
        msgs = [f"the campaign identity differs ({_short(old['identity'])} -> "
                f"{_short(identity)})"]
    others = [m for m in msgs if not m.startswith("the code changed")]
    if others or not code:
        raise CampaignError(f"{out_dir} holds another campaign: " + "; ".join(msgs)
                            + "; use another --out")
    if not allow_code_change:
        raise CampaignError(
            f"{out_dir}: {msgs[0]}; its recorded runs were made by the old code. Pass "
            "--allow-code-change to continue with the new code (earlier runs are kept as "
            "they are), or use another --out"
        )
    history = list(old.get("history") or [])
    history.append({"identity": identity, "at": _now(), "code": inputs["code"],
                    "event": "--allow-code-change"})
    doc = {**old, "identity": identity, "accepted": sorted(accepted | {identity}),
           "inputs": inputs, "history": history}
    _write_meta(meta, doc)
    return True, accepted | {identity}, (f"warning: {msgs[0]}; continuing with the new code "
                                         "(--allow-code-change); earlier runs are kept as "
                                         "they are")
