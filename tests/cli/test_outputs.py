"""Every output of every command: preflighted before any work, written whole or not at all,
``-`` for standard output, modes from the umask, memory refused before allocating."""

import errno
import json
import os
import stat
from pathlib import Path

import pytest
import typer

import beamroute.cli.animate as cli_animate
import beamroute.cli.reproduce as cli_reproduce
import beamroute.cli.solve as cli_solve
from beamroute import generate, solve
from beamroute.cli import main
from beamroute.cli.common import Output, available_memory, check_outputs
from beamroute.evaluate import evaluation_memory
from beamroute.experiments.config import SweepConfig, sweep_memory
from beamroute.formats import atomic, read_instance, read_solution, write_instance, write_solution
from beamroute.plotting import plot_plan, save_figure
from beamroute.plotting.animation import mp4_available
from full_disk import FullDisk


def _one_error(capsys, code: int, expected: int = 2) -> str:
    out, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == expected, (out, err)
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in out + err
    return lines[0]


def _mode(path: Path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.fixture
def umask():
    old = os.umask(0o022)
    os.umask(old)
    yield lambda m: os.umask(m)
    os.umask(old)


@pytest.fixture
def files(tmp_path):
    """A small instance file and its solution file."""
    inst = generate("A", 5, 2, seed=3)
    i = tmp_path / "inst.json"
    write_instance(i, inst)
    s = tmp_path / "sol.json"
    write_solution(s, inst, solve(inst, "ca", "cpsat"))
    return i, s


@pytest.fixture
def no_work(monkeypatch):
    """Make every command's work an error: a refusal must come before it."""

    def boom(*a, **k):
        raise AssertionError("the command started working before checking its outputs")

    for mod, name in (
        (cli_solve, "solve"),
        (cli_solve, "generate"),
        (cli_solve, "load_instance"),
        (cli_animate, "save_animation"),
        (cli_animate, "read_solution"),
        (cli_reproduce, "run_reproduce"),
    ):
        monkeypatch.setattr(mod, name, boom)


def _device(tmp_path: Path) -> Path:
    """A character device like /dev/null, made in tmp_path: a regression never hits the real one."""
    if os.geteuid() != 0:
        pytest.skip("making a device node needs root")
    dev = tmp_path / "devnull"
    os.mknod(dev, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    return dev


def _special(tmp_path: Path, kind: str, suffix: str = "") -> Path:
    if kind == "device":
        dev = _device(tmp_path)
        return dev.rename(dev.with_name(dev.name + suffix)) if suffix else dev
    p = tmp_path / f"special{suffix}"
    if kind == "fifo":
        os.mkfifo(p)
    else:
        p.mkdir()
    return p


def _argvs(i: Path, s: Path, target: Path) -> list[list[str]]:
    return [
        ["generate", "-n", "5", "-k", "2", "-o", str(target)],
        ["solve", str(i), "--solver", "cpsat", "--json", str(target)],
        ["solve", str(i), "--solver", "cpsat", "--plot", str(target)],
        ["animate", str(s), "-o", str(target), "--duration", "1", "--fps", "2"],
    ]


# --- refused before any work -------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["device", "fifo", "folder"])
def test_non_regular_outputs_refused_before_work(tmp_path, files, capsys, no_work, kind):
    i, s = files
    for k, argv in enumerate(_argvs(i, s, Path("PLACEHOLDER"))):
        suffix = {2: ".png", 3: ".gif"}.get(k, ".json")
        folder = tmp_path / f"case{k}"
        folder.mkdir()
        target = _special(folder, kind, suffix)
        before = os.stat(target)
        argv = [str(target) if a == "PLACEHOLDER" else a for a in argv]
        msg = _one_error(capsys, main(argv))
        assert "not a regular file" in msg and str(target) in msg, msg
        after = os.stat(target)
        assert (after.st_ino, after.st_mode) == (before.st_ino, before.st_mode)
        assert sorted(os.listdir(folder)) == [target.name]  # no temporary file either
    assert "not a folder" in _one_error(capsys, main(["reproduce", "--out", str(i)]))


def test_dev_null_and_dev_full_refused_by_the_preflight(capsys):
    # the real devices, through the check only (the command is not run)
    for dev in ("/dev/null", "/dev/full"):
        with pytest.raises(typer.Exit):
            check_outputs([Output("-o", Path(dev))])
        assert "a device" in capsys.readouterr().err
        assert stat.S_ISCHR(os.stat(dev).st_mode)


def test_output_equal_to_input_refused(tmp_path, files, capsys, no_work, monkeypatch):
    i, s = files
    monkeypatch.chdir(tmp_path)
    link = tmp_path / "link.json"
    link.symlink_to(i)
    hard = tmp_path / "hard.json"
    os.link(i, hard)
    (tmp_path / "sub").mkdir()
    params = tmp_path / "knobs.toml"
    params.write_text("[cpsat]\n")
    same_inst = [str(i), "./inst.json", "inst.json", "sub/../inst.json", str(link), str(hard)]
    before = i.read_bytes(), s.read_bytes(), params.read_bytes()
    for out in same_inst:
        for argv in (["solve", "inst.json", "--json", out], ["solve", str(link), "--json", out]):
            assert "is the input file" in _one_error(capsys, main(argv))
    assert "is the input file" in _one_error(
        capsys, main(["solve", "inst.json", "--params", str(params), "--json", "./knobs.toml"])
    )
    # animate: the solution, the --compare file, and the default name when SOLUTION ends in .gif
    assert "is the input file" in _one_error(capsys, main(["animate", "sol.json", "-o", "./sol.json"]))
    (tmp_path / "b.gif").write_bytes(s.read_bytes())
    assert "is the input file" in _one_error(capsys, main(["animate", "b.gif"]))
    assert "is the input file" in _one_error(
        capsys, main(["animate", "sol.json", "--compare", "b.gif", "-o", str(tmp_path / "b.gif")])
    )
    assert (i.read_bytes(), s.read_bytes(), params.read_bytes()) == before


def test_two_outputs_one_file_and_bad_names_refused(tmp_path, files, capsys, no_work):
    i, s = files
    assert "same file" in _one_error(
        capsys, main(["solve", str(i), "--json", str(tmp_path / "x.png"), "--plot", str(tmp_path / "x.png")])
    )
    assert "ending in .png, .pdf or .svg" in _one_error(
        capsys, main(["solve", str(i), "--plot", str(tmp_path / "x.gif")])
    )
    assert "ending in .gif or .mp4" in _one_error(capsys, main(["animate", str(s), "-o", "-"]))
    assert "standard output" in _one_error(capsys, main(["solve", str(i), "--plot", "-"]))
    assert "standard output" in _one_error(capsys, main(["reproduce", "--out", "-"]))
    (tmp_path / "file").write_text("x")
    msg = _one_error(capsys, main(["generate", "-o", str(tmp_path / "file" / "i.json")]))
    assert "not a folder" in msg
    assert os.listdir(tmp_path) == sorted(os.listdir(tmp_path)) and (tmp_path / "file").read_text() == "x"


def test_missing_folder_is_created(tmp_path, files, capsys):
    i, s = files
    out = tmp_path / "new" / "deeper" / "g.json"
    assert main(["generate", "-n", "5", "-k", "2", "-o", str(out)]) == 0
    assert read_instance(out).n == 5


# --- standard output ----------------------------------------------------------------------------


def test_dash_writes_json_to_stdout_and_nothing_else(files, capsys):
    i, s = files
    assert main(["generate", "-n", "5", "-k", "2", "--seed", "3", "-o", "-"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["format"] == "beamroute.instance/1" and "wrote standard output" in err
    assert json.loads(out) == json.loads(i.read_text())
    assert main(["solve", str(i), "--solver", "cpsat", "--json", "-"]) == 0
    out, err = capsys.readouterr()
    sol = json.loads(out)  # the whole of stdout is one JSON document
    assert sol["format"] == "beamroute.solution/1" and sol["status"] == "optimal"
    assert "status" in err and "optimal" in err  # the human summary went to stderr
    assert not Path("-").exists()


def test_dash_output_validates(files, tmp_path, capsys):
    i, _ = files
    assert main(["solve", str(i), "--solver", "cpsat", "--json", "-"]) == 0
    f = tmp_path / "piped.json"
    f.write_text(capsys.readouterr().out)
    assert read_solution(f).plan is not None
    assert main(["validate", str(f)]) == 0


# --- failures while writing ----------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize(
    "error",
    [OSError(errno.ENOSPC, "No space left on device"), PermissionError(errno.EACCES, "Permission denied")],
    ids=["ENOSPC", "EACCES"],
)
def test_failed_write_leaves_nothing_and_one_line(tmp_path, files, capsys, monkeypatch, error):
    i, s = files
    real_open = open
    monkeypatch.setattr(
        atomic, "open", lambda f, mode, **kw: FullDisk(real_open(f, mode, **kw), 16, error), raising=False
    )
    for k, suffix in enumerate((".json", ".json", ".png", ".gif")):
        folder = tmp_path / f"out{k}"
        folder.mkdir()
        target = folder / f"x{suffix}"
        target.write_text("old")  # an existing output is left whole
        argv = _argvs(i, s, target)[k]
        code = main(argv)
        out, err = capsys.readouterr()
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), (argv, err)
        assert error.strerror in lines[0] and str(target) in lines[0], lines[0]
        assert "Traceback" not in out + err
        assert target.read_text() == "old" and os.listdir(folder) == [target.name], argv
    # a new file: nothing at all is left
    code = main(["generate", "-n", "5", "-o", str(tmp_path / "fresh" / "g.json")])
    _one_error(capsys, code)
    assert os.listdir(tmp_path / "fresh") == []


def test_failed_task_write_in_reproduce_is_one_line(tmp_path, capsys, monkeypatch):
    real_open = open
    full = OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(
        atomic, "open", lambda f, mode, **kw: FullDisk(real_open(f, mode, **kw), 16, full), raising=False
    )
    out = tmp_path / "rep"
    code = main(
        [
            "reproduce",
            "--out",
            str(out),
            "--runs",
            "1",
            "--sizes",
            "3",
            "--scenarios",
            "A",
            "--robots",
            "2",
            "--solver",
            "cpsat",
            "--executor",
            "serial",
            "--sensitivity-runs",
            "0",
            "--no-figures",
            "-q",
            "--noise-figures",
            "",
        ]
    )
    assert "No space left on device" in _one_error(capsys, code)
    assert os.listdir(out / "tasks") == []


# --- modes under the umask -----------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("mask", [0o022, 0o077])
def test_every_output_kind_follows_umask(tmp_path, files, capsys, umask, mask):
    i, s = files
    umask(mask)
    want = 0o666 & ~mask
    outs = [
        tmp_path / "g.json",
        tmp_path / "s.json",
        tmp_path / "p.png",
        tmp_path / "p.pdf",
        tmp_path / "p.svg",
        tmp_path / "a.gif",
    ]
    assert main(["generate", "-n", "5", "-k", "2", "-o", str(outs[0])]) == 0
    assert main(["solve", str(i), "--solver", "cpsat", "--json", str(outs[1]), "--plot", str(outs[2])]) == 0
    for p in outs[3:5]:  # the other figure formats, through the same writer as --plot
        save_figure(plot_plan(read_instance(i), read_solution(s).plan).figure, p)
    assert main(["animate", str(s), "-o", str(outs[5]), "--duration", "1", "--fps", "2"]) == 0
    if mp4_available():
        outs.append(tmp_path / "a.mp4")
        assert main(["animate", str(s), "-o", str(outs[-1]), "--duration", "1", "--fps", "2"]) == 0
    capsys.readouterr()
    assert {p.name: oct(_mode(p)) for p in outs} == {p.name: oct(want) for p in outs}
    assert sorted(os.listdir(tmp_path)) == sorted(p.name for p in outs + [i, s])  # no temporary files


@pytest.mark.slow
@pytest.mark.parametrize("mask", [0o022, 0o077])
def test_reproduce_outputs_follow_umask(tmp_path, capsys, umask, mask):
    umask(mask)
    out = tmp_path / "rep"
    code = main(
        [
            "reproduce",
            "--out",
            str(out),
            "--runs",
            "1",
            "--sizes",
            "3",
            "--scenarios",
            "A",
            "--robots",
            "2",
            "--solver",
            "cpsat",
            "--executor",
            "serial",
            "--sensitivity-runs",
            "0",
            "-q",
            "--noise-figures",
            "",
        ]
    )
    assert code == 0, capsys.readouterr()
    written = [p for p in out.rglob("*") if p.is_file()]
    kinds = {p.suffix for p in written}
    assert {".csv", ".json", ".md", ".png", ".pdf", ".jsonl"} <= kinds
    assert {p.name: oct(_mode(p)) for p in written} == {p.name: oct(0o666 & ~mask) for p in written}
    assert not [p for p in out.rglob(".*")]  # no temporary file


# --- memory --------------------------------------------------------------------------------------


def test_evaluate_draws_beyond_memory_refused(files, capsys, monkeypatch):
    i, s = files
    import beamroute.cli.verify as cli_verify

    monkeypatch.setattr(cli_verify, "evaluate", lambda *a, **k: pytest.fail("evaluated"))
    avail = available_memory()
    assert avail is not None and avail > 0
    draws = int(2 * avail // evaluation_memory(5, 3, 2, 1)) + 1  # twice all of it (others may free some)
    msg = _one_error(capsys, main(["evaluate", str(s), "--draws", str(draws)]))
    assert f"--draws {draws}" in msg and "GiB" in msg and "available" in msg
    for huge in ("1000000000", str(10**18)):
        assert "memory" in _one_error(capsys, main(["evaluate", str(s), "--draws", huge]))
    monkeypatch.undo()
    assert main(["evaluate", str(s), "--draws", "8"]) == 0


def test_evaluation_memory_matches_the_arrays():
    # the channel draw [draws, B, n] float64 is the bulk: 3 copies at the peak
    assert evaluation_memory(100, 3, 1, 1000) == 8 * 1000 * (3 * 3 * 100 + 6 + 4)
    assert evaluation_memory(2, 3, 5, 1) == 8 * (3 * 3 * 2 + 6 * 4 + 4 * 2)  # at most n served at once


def test_reproduce_beyond_memory_refused_before_running(tmp_path, capsys, no_work):
    for argv in (
        ["--runs", str(10**12)],
        ["--draws", str(10**12)],
        ["--sizes", "10000", "--workers", "64"],
        ["--workers", "100000"],
    ):
        msg = _one_error(capsys, main(["reproduce", "--out", str(tmp_path / "r"), *argv]))
        assert "memory" in msg and "available" in msg, msg
    assert not (tmp_path / "r").exists()
    assert "from 1 to 10000" in _one_error(
        capsys, main(["reproduce", "--out", str(tmp_path / "r"), "--sizes", "10001"])
    )
    assert "reversal variants" in _one_error(
        capsys, main(["reproduce", "--out", str(tmp_path / "r"), "--robots", "20", "--sizes", "20"])
    )


def test_sweep_memory_counts_workers_and_tasks():
    cfg = SweepConfig(runs=10, sizes=(100,), scenarios=("A",), solver="cpsat")
    one, two = sweep_memory(cfg, 1), sweep_memory(cfg, 2)
    assert two - one == one - 10 * 16 * 2**10  # a second worker adds one more peak task
    assert sweep_memory(cfg, 1000) == sweep_memory(cfg, 10)  # never more workers than tasks


def test_gif_beyond_memory_refused_before_drawing(files, tmp_path, capsys, monkeypatch):
    import beamroute.resources as resources

    _, s = files
    monkeypatch.setattr(resources, "available_memory", lambda: 10 * 2**20)  # a 10 MiB machine
    msg = _one_error(capsys, main(["animate", str(s), "-o", str(tmp_path / "a.gif")]))
    assert "frames of" in msg and "available" in msg and "--dpi" in msg
    assert sorted(os.listdir(tmp_path)) == ["inst.json", "sol.json"]


# --- numbers at the edge of the options ------------------------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["animate", "SOL", "--duration", "1e308"],
        ["animate", "SOL", "--hold", "1e308"],
        ["animate", "SOL", "--hold", "1e6"],
        ["animate", "SOL", "--fps", "nan"],
        ["animate", "SOL", "--dpi", "inf"],
        ["animate", "SOL", "--channel-seed", "-1"],
        ["evaluate", "SOL", "--channel-seed", "-1"],
        ["evaluate", "SOL", "--noise-figure-db", "1e308"],
        ["evaluate", "SOL", "--noise-figure-db", "nan"],
        ["evaluate", "SOL", "--draws", "0"],
        ["evaluate", "SOL", "--draws", "-5"],
        ["solve", "INST", "--channel-seed", "-1"],
        ["generate", "--seed", "-1"],
    ],
)
def test_edge_numbers_are_one_line_errors(files, tmp_path, capsys, argv):
    i, s = files
    argv = [str(s) if a == "SOL" else str(i) if a == "INST" else a for a in argv]
    argv += ["-o", str(tmp_path / "x.gif")] if argv[0] == "animate" else []
    argv += ["-o", str(tmp_path / "x.json")] if argv[0] == "generate" else []
    _one_error(capsys, main(argv))
    assert sorted(os.listdir(tmp_path)) == ["inst.json", "sol.json"]


@pytest.mark.parametrize(
    "argv",
    [
        ["--noise-figures", "nan"],
        ["--noise-figures", "5,inf"],
        ["--noise-figure-db", "inf"],
        ["--sensitivity-service", "nan"],
        ["--sensitivity-service", "0"],
        ["--time-limit", "inf"],
        ["--service-s", "inf"],
        ["--seed", "-1"],
        ["--runs", "0"],
        ["--draws", "0"],
        ["--sizes", "0"],
        ["--sizes", "1e9"],
        ["--sizes", str(10**30)],
        ["--robots", str(10**30)],
    ],
)
def test_reproduce_edge_numbers_refused_before_running(tmp_path, capsys, no_work, argv):
    _one_error(capsys, main(["reproduce", "--out", str(tmp_path / "r"), *argv]))
    assert not (tmp_path / "r").exists()


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs /proc")
def test_file_descriptor_link_output_refused(tmp_path, files, capsys, no_work):
    i, _ = files
    victim = tmp_path / "victim.txt"
    with open(victim, "w") as fh:  # as /dev/stdout would be, but a descriptor of our own file
        fh.write("mine")
        fh.flush()
        link = tmp_path / "stdout.json"
        link.symlink_to(f"/proc/self/fd/{fh.fileno()}")
        msg = _one_error(capsys, main(["generate", "-o", str(link)]))
        assert "file descriptor" in msg and "use - for standard output" in msg
        assert "file descriptor" in _one_error(capsys, main(["solve", str(i), "--json", str(link)]))
    assert victim.read_text() == "mine"


def test_export_outputs_preflighted_and_dash(tmp_path, files, capsys, monkeypatch):
    import beamroute.cli.export as cli_export

    i, s = files
    before = s.read_bytes()
    assert "is the input file" in _one_error(capsys, main(["export", str(s), "--format", "vrplib", "-o", str(s)]))
    assert "not a folder" in _one_error(capsys, main(["export", str(s), "--format", "vda5050", "-o", str(i)]))
    assert "standard output" in _one_error(capsys, main(["export", str(s), "--format", "vda5050", "-o", "-"]))
    fifo = tmp_path / "f.sol"
    os.mkfifo(fifo)
    assert "FIFO" in _one_error(capsys, main(["export", str(s), "--format", "vrplib", "-o", str(fifo)]))
    assert s.read_bytes() == before
    assert main(["export", str(s), "--format", "vrplib", "-o", "-"]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("Route #1:") and "wrote standard output" in err
    assert out == cli_export.vrplib_solution_text(read_solution(s).instance, read_solution(s).plan)


@pytest.mark.slow
def test_report_outputs_preflighted_and_dash(tmp_path, files, capsys):
    i, s = files
    before = s.read_bytes()
    assert "is the input file" in _one_error(capsys, main(["report", str(s), "-o", str(s)]))
    (tmp_path / "b.html").write_bytes(before)
    assert "is the input file" in _one_error(capsys, main(["report", str(tmp_path / "b.html")]))
    assert "ending in .html or .htm" in _one_error(capsys, main(["report", str(s), "-o", str(tmp_path / "x.txt")]))
    fifo = tmp_path / "p.html"
    os.mkfifo(fifo)
    assert "FIFO" in _one_error(capsys, main(["report", str(s), "-o", str(fifo)]))
    assert s.read_bytes() == before
    assert main(["report", str(s), "-o", "-", "--frames", "2"]) == 0
    out, err = capsys.readouterr()
    assert out.lstrip().lower().startswith("<!doctype html") and "wrote standard output" in err
