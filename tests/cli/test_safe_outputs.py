"""Outputs and ``--follow`` that used to go wrong: a planted link
followed, an export overwriting its input or leaving old orders behind, paths read as markup,
a planner stopped by one line, numeric options without their range check."""

from __future__ import annotations

import json
import os
import stat
import time

import pytest

from beamroute import generate, solve
from beamroute.cli import main
from beamroute.formats import atomic_write_text, write_solution
from beamroute.formats.atomic import PlantedLinkError, planted_link
from beamroute.formats.export import vda5050 as vda
from conftest import one_line_error, run_cli

LINE = {"at_s": 30.0, "type": "delay", "robot": 2, "delay_s": 20.0}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("trust-out")
    assert (
        main(
            [
                "generate",
                "--scenario",
                "B",
                "-n",
                "6",
                "-k",
                "3",
                "--seed",
                "1",
                "--horizon",
                "600",
                "-o",
                str(d / "inst.json"),
            ]
        )
        == 0
    )
    assert main(["solve", str(d / "inst.json"), "--solver", "brute", "--json", str(d / "plan.json"), "-q"]) == 0
    two = generate("A", 5, 2, seed=2)
    write_solution(d / "two.json", two, solve(two, "ca", "heuristic", params={"iterations": 50}))
    return d


# ------------------------------------------------------------------ planted links
@pytest.mark.skipif(os.geteuid() != 0, reason="planting a link of another user needs root (lchown)")
def test_a_link_planted_by_another_user_in_a_sticky_folder_is_refused(tmp_path, files, capsys):
    shared = tmp_path / "tmp"
    shared.mkdir()
    os.chmod(shared, 0o1777)
    victim = tmp_path / "victim.json"
    victim.write_text("precious\n")
    link = shared / "plan.json"
    link.symlink_to(victim)
    os.lchown(link, 65534, 65534)  # nobody's link
    assert planted_link(link) == str(link)
    code, _, err = run_cli(
        ["solve", str(files / "inst.json"), "--solver", "heuristic", "--iterations", "20", "-q", "--json", str(link)],
        capsys,
    )
    one_line_error(code, err, "symbolic link of another user", "sticky")
    with pytest.raises(PlantedLinkError):
        atomic_write_text(link, "x")
    assert victim.read_text() == "precious\n"
    # through a planted link to a folder too
    dlink = shared / "out"
    dlink.symlink_to(tmp_path)
    os.lchown(dlink, 65534, 65534)
    with pytest.raises(PlantedLinkError):
        atomic_write_text(dlink / "victim.json", "x")
    assert victim.read_text() == "precious\n"
    # the user's own link, or one in a folder that is not sticky, is followed as before
    os.lchown(link, os.geteuid(), os.getegid())
    assert planted_link(link) is None
    atomic_write_text(link, "mine\n")
    assert victim.read_text() == "mine\n" and link.is_symlink()


# ------------------------------------------------------------------ export
def test_export_into_the_inputs_folder_does_not_overwrite_it(tmp_path, files, capsys):
    src = tmp_path / "robot1.json"
    src.write_bytes((files / "plan.json").read_bytes())
    before = src.read_bytes()
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        code, _, err = run_cli(["export", "robot1.json", "--format", "vda5050", "-o", "."], capsys)
    finally:
        os.chdir(cwd)
    one_line_error(code, err, "input file", "robot1.json")
    assert src.read_bytes() == before


def test_export_serials_naming_the_input_are_refused(tmp_path, files, capsys):
    src = tmp_path / "plan.json"
    src.write_bytes((files / "plan.json").read_bytes())
    out = tmp_path / "orders"
    code, _, err = run_cli(["export", str(src), "--format", "vda5050", "-o", str(out), "--serials", "a,b,c"], capsys)
    assert code == 0, err
    link = out / "b.json"
    link.unlink()
    link.symlink_to(src)  # an order file that is a link to the input
    code, _, err = run_cli(["export", str(src), "--format", "vda5050", "-o", str(out), "--serials", "a,b,c"], capsys)
    one_line_error(code, err, "input file")
    assert json.loads(src.read_text())["format"] == "beamroute.solution/1"


def test_an_export_folder_is_one_unit_stale_orders_removed_and_named(tmp_path, files, capsys):
    out = tmp_path / "orders"
    code, printed, err = run_cli(["export", str(files / "plan.json"), "--format", "vda5050", "-o", str(out)], capsys)
    assert code == 0, err
    assert sorted(p.name for p in out.iterdir()) == ["robot1.json", "robot2.json", "robot3.json"]
    code, printed, err = run_cli(["export", str(files / "two.json"), "--format", "vda5050", "-o", str(out)], capsys)
    assert code == 0, err
    assert sorted(p.name for p in out.iterdir()) == ["robot1.json", "robot2.json"]
    assert "removed 1 order(s) of an earlier export: robot3.json" in printed
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging left
    (out / "notes.txt").write_text("mine")
    code, _, err = run_cli(["export", str(files / "plan.json"), "--format", "vda5050", "-o", str(out)], capsys)
    one_line_error(code, err, "notes.txt", "not a VDA 5050 order")
    assert (out / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "robot1.json", "robot2.json"]


def test_a_failure_at_order_k_leaves_the_folder_as_it_was(tmp_path, files, capsys, monkeypatch):
    out = tmp_path / "orders"
    assert main(["export", str(files / "two.json"), "--format", "vda5050", "-o", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real, calls = os.fsync, []

    def flaky(fd):
        calls.append(fd)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(fd)

    monkeypatch.setattr(os, "fsync", flaky)
    code, _, err = run_cli(["export", str(files / "plan.json"), "--format", "vda5050", "-o", str(out)], capsys)
    one_line_error(code, err, "--out", "No space left")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--header-id", "4294967296"], ["--header-id"]),
        (["--start", "9999-12-31T23:59:00Z"], ["--start", "9999"]),
        (["--start", "0001-01-01T00:00:00Z"], []),
        (["--serials", "a,a,b"], ["'a' is given twice"]),
        (["--serials", "a,b"], ["3 robot(s) but 2"]),
    ],
)
def test_export_options_are_range_checked(tmp_path, files, capsys, argv, words):
    code, _, err = run_cli(
        ["export", str(files / "plan.json"), "--format", "vda5050", "-o", str(tmp_path / "o"), *argv], capsys
    )
    if not words:
        assert code == 0, err
        return
    one_line_error(code, err, *words)
    assert "got 3" not in err or "but 2" in err
    assert not (tmp_path / "o").exists()


def test_export_accepts_the_largest_header_id(tmp_path, files):
    paths = vda.write_vda5050(tmp_path / "o", *_inst_plan(files), header_id=vda.MAX_HEADER_ID)
    assert json.loads(paths[0].read_text())["headerId"] == 2**32 - 1


def _inst_plan(files):
    from beamroute.formats import read_solution

    sol = read_solution(files / "plan.json")
    return sol.instance, sol.plan


# ------------------------------------------------------------------ markup
@pytest.mark.parametrize("command", ["export", "solve", "replan", "follow"])
def test_output_paths_are_never_markup(tmp_path, files, capsys, monkeypatch, command):
    out = tmp_path / "a[/]b[bold]"
    if command == "export":
        argv = ["export", str(files / "plan.json"), "--format", "vda5050", "-o", str(out)]
    elif command == "solve":
        argv = [
            "solve",
            str(files / "inst.json"),
            "--solver",
            "heuristic",
            "--iterations",
            "20",
            "--json",
            str(out) + ".json",
        ]
    else:
        ev = tmp_path / "[/]ev.json"
        ev.parent.mkdir()
        ev.write_text(
            json.dumps({"format": "beamroute.events/1", "events": [LINE]})
            if command == "replan"
            else json.dumps(LINE) + "\n"
        )
        argv = ["replan", str(files / "plan.json"), "--events", str(ev), "-o", str(out) + ".json", "--solver", "brute"]
        if command == "follow":
            argv.append("--follow")
    code, printed, err = run_cli(argv, capsys)
    assert code == 0, err
    assert "[/]" in printed


# ------------------------------------------------------------------ --follow
def test_follow_survives_invalid_utf8_long_lines_and_garbage(tmp_path, files, capsys, monkeypatch):
    from beamroute.cli import replan_follow

    monkeypatch.setattr(replan_follow, "MAX_LINE_BYTES", 4096)
    ev = tmp_path / "ev.jsonl"
    lines = [
        b"\xff\xfe{not utf-8}",
        b"x" * 10_000,
        b"[]",
        b"42",
        b'{"type": 5}',
        b'{"at_s": "x", "type": "delay"}',
        b'{"a": 1, "a": 2}',
        b"[" * 100 + b"]" * 100,
        b'{"at_s": 1e400, "type": "delay"}',
        json.dumps(LINE).encode(),
    ]
    ev.write_bytes(b"\n".join(lines) + b"\n")
    out = tmp_path / "live.json"
    t0 = time.perf_counter()
    code, printed, err = run_cli(
        ["replan", str(files / "plan.json"), "--events", str(ev), "--follow", "-o", str(out), "--solver", "brute"],
        capsys,
    )
    assert time.perf_counter() - t0 < 60
    assert code == 2
    errors = [ln for ln in err.splitlines() if ln.strip()]
    assert [ln.split(":")[1].strip() for ln in errors] == [f"--events line {i}" for i in range(1, 10)], err
    assert "not UTF-8" in errors[0] and "longer than" in errors[1]
    assert all(ln.endswith("the plan stays as it was") for ln in errors)
    assert f"line {len(lines)}: re-plan at 30 s" in printed  # the last, good line is re-planned
    assert json.loads(out.read_text())["history"][-1]["at_s"] == 30.0


# ------------------------------------------------------------------ pareto
def test_pareto_checks_out_and_draws_before_the_sweep(tmp_path, files, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    t0 = time.perf_counter()
    code, _, err = run_cli(["pareto", str(files / "inst.json"), "--out", str(blocker)], capsys)
    one_line_error(code, err, "--out")
    code, _, err = run_cli(
        ["pareto", str(files / "inst.json"), "--out", str(tmp_path / "f"), "--draws", "1000000000"], capsys
    )
    one_line_error(code, err, "--draws", "memory")
    assert time.perf_counter() - t0 < 20
    assert not (tmp_path / "f").exists()


def test_output_folders_keep_modes_of_the_umask(tmp_path, files):
    old = os.umask(0o027)
    try:
        paths = vda.write_vda5050(tmp_path / "o", *_inst_plan(files))
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(tmp_path / "o").st_mode) == 0o750
    assert stat.S_IMODE(os.stat(paths[0]).st_mode) == 0o640


def test_pareto_channel_seed_is_range_checked(files, tmp_path, capsys):
    code, _, err = run_cli(
        ["pareto", str(files / "inst.json"), "--out", str(tmp_path / "f"), "--channel-seed", "-1"], capsys
    )
    one_line_error(code, err, "--channel-seed")


def test_warnings_on_the_command_line_are_one_line_and_numpy_ones_silent(capsys):
    import importlib
    import warnings

    import numpy as np

    cli_app = importlib.import_module("beamroute.cli.app")  # the module (beamroute.cli.app is also the Typer app)
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = cli_app._one_line_warning
        with np.errstate(over="warn"):
            np.float64(1e308) * 10
        warnings.warn("something\naccepted", UserWarning, stacklevel=1)
    err = capsys.readouterr().err
    assert err == "warning: something accepted\n"


# ------------------------------------------------------------------ simulate --arrivals (a CSV reader too)
@pytest.mark.parametrize(
    "content, words",
    [
        ("at_s,vertex\n10,\u00b2\n", ["row 2", "vertex", "whole number"]),
        ("at_s,x_m,y_m\n10,\u0665,2\n", ["row 2", "x_m"]),
        ("at_s,x_m,y_m\n10," + "1" * 200_000 + ",2\n", ["line 2"]),
        ("at_s,x_m\n10,2\n", ["row 2", "y_m"]),
        (b"at_s,x_m,y_m\n\xff,1,2\n", ["not UTF-8"]),
    ],
)
def test_arrivals_go_through_the_guarded_entry(tmp_path, files, capsys, content, words):
    f = tmp_path / "arr.csv"
    f.write_bytes(content if isinstance(content, bytes) else content.encode())
    code, _, err = run_cli(
        ["simulate", str(files / "inst.json"), "--out", str(tmp_path / "o"), "--arrivals", str(f), "--shift-s", "300"],
        capsys,
    )
    one_line_error(code, err, "--arrivals", *words)
    assert "invalid literal" not in err


def test_arrivals_from_a_fifo_or_device_are_refused_without_waiting(tmp_path, files, capsys):
    fifo = tmp_path / "arr.csv"
    os.mkfifo(fifo)
    for path in (fifo, "/dev/zero"):
        t0 = time.perf_counter()
        code, _, err = run_cli(
            [
                "simulate",
                str(files / "inst.json"),
                "--out",
                str(tmp_path / "o"),
                "--arrivals",
                str(path),
                "--shift-s",
                "300",
            ],
            capsys,
        )
        one_line_error(code, err, "--arrivals")
        assert time.perf_counter() - t0 < 10


def test_arrivals_with_a_bom_are_read(tmp_path, files, capsys):
    f = tmp_path / "arr.csv"
    f.write_bytes(b"\xef\xbb\xbfat_s,x_m,y_m\n10,5,2\n")
    code, _, err = run_cli(
        [
            "simulate",
            str(files / "inst.json"),
            "--out",
            str(tmp_path / "o"),
            "--arrivals",
            str(f),
            "--shift-s",
            "300",
            "--no-figures",
        ],
        capsys,
    )
    assert code == 0, err
