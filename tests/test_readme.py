"""The README works verbatim: its shell blocks run, as written and in order, in a copy of the
repository (the way PyVRP and many projects test their documentation).

* "Two commands for a fresh machine" gives exactly two one-line commands; the second (the
  tests) is the last line of ``.ci/run``; the first is the install and then the main job, whose
  job part (after the install) runs here.
* Every line of the command-line blocks runs in one bash session in the copy: ``. .venv/bin/activate``
  there puts a ``beamroute`` on the PATH that runs this checkout's package with this Python
  (the install itself is what ``.ci/run`` tests). Each command must exit 0, and every file it
  writes in the repository's folder must be git-ignored.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
_BLOCK = re.compile(r"```bash\n(.*?)```", re.S)


def _section(text: str, title: str) -> str:
    start = text.index(f"## {title}\n")
    end = text.find("\n## ", start + 3)
    return text[start : end if end >= 0 else None]


def _blocks(text: str) -> list[str]:
    return [m.group(1) for m in _BLOCK.finditer(text)]


def _lines(block: str) -> list[str]:
    return [ln for ln in block.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]


def fresh_machine_commands() -> list[str]:
    """The commands of "Two commands for a fresh machine", one per block."""
    blocks = _blocks(_section(README.read_text(encoding="utf-8"), "Two commands for a fresh machine"))
    return [ln for b in blocks for ln in _lines(b)]


def command_lines() -> list[str]:
    """Every command of the other shell blocks, in order."""
    text = README.read_text(encoding="utf-8")
    fresh = _section(text, "Two commands for a fresh machine")
    rest = text.replace(fresh, "")
    return [ln for b in _blocks(rest) for ln in _lines(b)]


def test_two_commands_for_a_fresh_machine_and_ci_runs_the_second():
    install, tests = fresh_machine_commands()  # exactly two
    ci = [ln for ln in (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines() if ln.strip()]
    assert ci[-1] == tests, "the README's test command and .ci/run's last line differ"
    # both install the locked packages (hashes checked), then the project itself without its deps
    project = " && .venv/bin/pip install -q --no-deps --no-build-isolation -e . && "
    assert install.startswith(
        "python3 -m venv .venv && .venv/bin/pip install -q --require-hashes -r "
        "requirements/runtime.txt" + project + ".venv/bin/beamroute "
    )
    assert tests.startswith(
        "python3 -m venv .venv && .venv/bin/pip install -q --require-hashes -r requirements/ci.txt" + project
    )


def test_every_file_the_commands_read_exists_or_is_made_before():
    """A file argument of a command is shipped (tracked or in ``examples/``) or written by an
    earlier command (``-o``, ``--out``, ``--json``, ``--plot``, ``>``)."""
    made: set[str] = set()
    for line in [fresh_machine_commands()[0].split(" && ")[-1], *command_lines()]:
        code = line.split("  #")[0]
        words = shlex.split(code.replace(" > ", " --redirect "))
        outs = {
            words[i + 1] for i, w in enumerate(words[:-1]) if w in ("-o", "--out", "--json", "--plot", "--redirect")
        }
        for w in words:
            if re.fullmatch(r"[\w./-]+\.(json|vrp|txt|toml|yaml)", w) and w not in outs:
                assert w in made or (ROOT / w).is_file(), f"README: {line!r} reads {w}, which nothing makes"
        made |= outs


def test_every_output_the_commands_name_is_git_ignored():
    """Fast tier twin of the verbatim run's last check: each ``-o``/``--out``/``--json``/``--plot``/``>``
    target of the README's commands is git-ignored here (``pareto --out front/`` once was not)."""
    for line in [fresh_machine_commands()[0].split(" && ")[-1], *command_lines()]:
        words = shlex.split(line.split("  #")[0].replace(" > ", " --redirect "))
        for i, w in enumerate(words[:-1]):
            out = words[i + 1]
            if w not in ("-o", "--out", "--json", "--plot", "--redirect") or out == "-":
                continue
            top = out.split("/")[0]
            name = f"{top}/" if out.endswith("/") or "/" in out.rstrip("/") else top
            ignored = subprocess.run(["git", "check-ignore", "-q", "--no-index", name], cwd=ROOT).returncode == 0
            assert ignored, f"README: {line!r} writes {out}, which .gitignore does not ignore"


def _fake_venv(copy: Path) -> None:
    """``.venv/bin/beamroute`` (this checkout's package, this Python) and ``.venv/bin/activate``."""
    bin_dir = copy / ".venv" / "bin"
    bin_dir.mkdir(parents=True)
    exe = bin_dir / "beamroute"
    exe.write_text(
        f'#!/bin/sh\nPYTHONPATH={shlex.quote(str(ROOT / "src"))} exec {shlex.quote(sys.executable)} -m beamroute "$@"\n'
    )
    exe.chmod(0o755)
    (bin_dir / "activate").write_text(f'export PATH={shlex.quote(str(bin_dir))}:"$PATH"\n')


def _copy_repo(dest: Path) -> None:
    files = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.splitlines()
    for f in files:
        src = ROOT / f
        if src.is_file():
            (dest / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / f)


@pytest.mark.slow
def test_readme_commands_run_verbatim_in_order(tmp_path):
    copy = tmp_path / "repo"
    copy.mkdir()
    _copy_repo(copy)
    _fake_venv(copy)
    before = {p.relative_to(copy) for p in copy.rglob("*")}
    install = fresh_machine_commands()[0].split(" && ")
    lines = [install[-1], *command_lines()]
    script = ["cd " + shlex.quote(str(copy))]
    for k, line in enumerate(lines):
        script += [line, f'rc=$?; if [ $rc -ne 0 ]; then echo "README command {k} failed (exit $rc)" >&2; exit 1; fi']
    env = {**os.environ, "MPLBACKEND": "Agg", "COLUMNS": "120"}
    env.pop("PYTHONPATH", None)
    proc = subprocess.run(["bash", "-c", "\n".join(script)], env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, f"{proc.stderr[-3000:]}\n--- stdout ---\n{proc.stdout[-2000:]}"
    assert "Traceback" not in proc.stderr
    for name in (
        "plan.json",
        "cua.json",
        "plan.png",
        "plan.html",
        "plan.gif",
        "floor_plan.json",
        "results/report.html",
    ):
        assert (copy / name).is_file(), name
    # what the commands wrote in the repository's folder is git-ignored there
    new = sorted(
        {
            p.relative_to(copy).parts[0]
            for p in copy.rglob("*")
            if p.relative_to(copy) not in before and p.relative_to(copy).parts[0] != ".venv"
        }
    )
    for top in new:
        name = f"{top}/" if (copy / top).is_dir() else str(top)  # "/results/" matches a folder only
        ignored = subprocess.run(["git", "check-ignore", "-q", "--no-index", name], cwd=ROOT).returncode == 0
        assert ignored, f"README commands write {top}, which .gitignore does not ignore"
