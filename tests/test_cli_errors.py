"""Bad input and failures at the ``softgrip`` boundary: one line, the right exit status, no traceback.

The table runs every command's flags with values a careless or hostile user types (out of range,
a unit slip, NaN, a path under a file, ...) through :func:`softgrip_env.cli.main` in-process. Each
value is refused before anything is computed, so the whole table costs about as much as importing
the commands. The boundary itself (Ctrl-C, I/O errors, unexpected exceptions, ``--debug``) is
checked by making a command raise.
"""

from __future__ import annotations

import errno
import types

import pytest

from softgrip_env import cli, units
from softgrip_env.fem import sweep_command
from softgrip_env.mjcf.actuation import MAX_PRESSURE_LIMIT_PA
from softgrip_env.mjcf.control import SimulationUnstable

# (argv, words the one-line message must contain, exit status). "{file}" is a regular file,
# "{under}" a path below it, "{dir}" an empty folder, "{tmp}" the test's folder.
CASES = [
    # top level
    (["no-such-command"], ["invalid choice"], 2),
    # build-assets
    (["build-assets", "--out", "{under}"], ["{file}", "is a file"], 1),
    (["build-assets", "--out", "{file}"], ["{file}", "is a file"], 1),
    # render
    (["render", "--pressure-kpa", "-5"], ["--pressure-kpa", "-5", "[0, 100] kPa"], 2),
    (["render", "--pressure-kpa", "80"], ["--pressure-kpa", "80", "[0, 60] kPa", "max_pressure_pa"], 2),
    (["render", "--pressure-kpa", "nan"], ["--pressure-kpa", "nan", "kPa"], 2),
    (["render", "--spacing-mm", "0.03"], ["--spacing-mm", "0.03", "(25, 100] mm"], 2),
    (["render", "--spacing-mm", "abc"], ["--spacing-mm", "abc", "mm"], 2),
    (["render", "--duration-s", "0"], ["--duration-s", "0", "[0.1, 20] s"], 2),
    (["render", "--duration-s", "1e6"], ["--duration-s", "1e6", "s"], 2),
    (["render", "--scene", "moon"], ["--scene", "moon"], 2),
    (["render", "--finger-model", "tentacle"], ["--finger-model", "tentacle"], 2),
    (["render", "--out", "{tmp}/clip.txt"], ["--out", "clip.txt", ".mp4"], 2),
    (["render", "--out", "{under}/clip.mp4"], ["{file}", "is a file"], 1),
    # lift
    (["lift", "--pressure-kpa", "-5"], ["--pressure-kpa", "-5", "[0, 100] kPa"], 2),
    (["lift", "--pressure-kpa", "20000"], ["--pressure-kpa", "20000", "kPa"], 2),
    (["lift", "--pressure-kpa", "61"], ["--pressure-kpa", "61", "[0, 60] kPa"], 2),
    (["lift", "--pressure-kpa", "inf"], ["--pressure-kpa", "inf"], 2),
    (["lift", "--spacing-mm", "30000"], ["--spacing-mm", "30000", "(25, 100] mm"], 2),
    (["lift", "--spacing-mm", "25"], ["--spacing-mm", "25", "(25, 100] mm"], 2),
    (["lift", "--finger-model", "tentacle"], ["--finger-model", "tentacle"], 2),
    (["lift", "--actuation-file", "{tmp}/missing.json"], ["missing.json"], 2),
    (["lift", "--actuation-file", "{binary}"], ["--actuation-file", "binary.json", "UTF-8"], 2),
    (["lift", "--out", "{under}"], ["{file}", "is a file"], 1),
    (["lift", "--out", "{file}"], ["{file}", "is a file"], 1),
    (["lift", "--out", "{foreign}"], ["--out", "notes.txt"], 2),
    (["lift", "--no-such-flag"], ["--no-such-flag"], 2),
    # pick-up
    (["pick-up", "--pressure-kpa", "-5"], ["--pressure-kpa", "-5", "[0, 100] kPa"], 2),
    (["pick-up", "--pressure-kpa", "61"], ["--pressure-kpa", "61", "[0, 60] kPa"], 2),
    (["pick-up", "--spacing-mm", "0.03"], ["--spacing-mm", "0.03", "(25, 100] mm"], 2),
    (["pick-up", "--ball-density-kg-m3", "7.85"], ["--ball-density-kg-m3", "7.85", "[10, 25000] kg/m^3"], 2),
    (["pick-up", "--ball-density-kg-m3", "nan"], ["--ball-density-kg-m3", "nan"], 2),
    (["pick-up", "--out", "{under}"], ["{file}", "is a file"], 1),
    (["pick-up", "--out", "{foreign}"], ["--out", "notes.txt"], 2),
    # validate
    (["validate", "--out", "{under}"], ["{file}", "is a file"], 1),
    (["validate", "--out", "{foreign}"], ["--out", "notes.txt"], 2),
    (["validate", "--in-sample", "yes"], ["yes"], 2),
    # rebuild
    (["rebuild", "--only", "fitz"], ["--only", "fitz", "sweeps, fits"], 2),
    (["rebuild", "--root", "{file}"], ["--root", "{file}"], 2),
    (["rebuild", "--root", "{dir}"], ["--root", "{dir}", "calibration"], 2),
    # study
    (["study", "sideways"], ["sideways"], 2),
    (["study", "static-ball", "--backend", "ansys"], ["--backend", "ansys"], 2),
    (["study", "lift-map", "--backend", "fem"], ["--backend", "lift map"], 2),
    (["study", "static-ball", "--backend", "fem", "--fem-sweeps", "{file}"], ["--fem-sweeps", "not a folder"], 2),
    (["study", "static-ball", "--backend", "fem", "--fem-sweeps", "{dir}"], ["ball_rs30.csv"], 1),  # missing input file
    (["study", "static-ball", "--actuation-file", "{binary}"], ["--actuation-file", "UTF-8"], 2),
    (["study", "static-ball", "--out", "{under}"], ["{file}", "is a file"], 1),
    (["study", "lift-map", "--out", "{foreign}"], ["--out", "notes.txt"], 2),
    # calibrate
    (["calibrate"], ["--sweep"], 2),
    (["calibrate", "--sweep", "{tmp}/missing.csv", "--out", "{tmp}/fit.json"], ["missing.csv"], 2),
    (["calibrate", "--sweep", "{binary}", "--out", "{tmp}/fit.json"], ["--sweep", "binary.json", "UTF-8"], 2),
    (["calibrate", "--sweep", "x.csv", "--fields", "stifness", "--out", "{tmp}/fit.json"], ["--fields", "stifness"], 2),
    (["calibrate", "--sweep", "x.csv", "--out", "{file}"], ["--out", "exists"], 2),
    (["calibrate", "--sweep", "x.csv", "--out", "{under}/fit.json"], ["{file}", "is a file"], 1),
    (["calibrate", "--sweep", "x.csv", "--finger-model", "tentacle"], ["--finger-model", "tentacle"], 2),
    # design-study
    (["design-study", "{tmp}/missing.toml", "--out", "{tmp}/o"], ["missing.toml", "cannot be read"], 2),
    (["design-study", "{binary}", "--out", "{tmp}/o"], ["binary.json", "UTF-8"], 2),
    (["design-study", "{file}", "--out", "{tmp}/o"], ["a_file", "'.toml', '.json'"], 2),
    (
        ["design-study", "d.toml", "--out", "o", "--fem-pressures-kpa", "20000"],
        ["--fem-pressures-kpa", "20000", "(0, 100] kPa"],
        2,
    ),
    (["design-study", "d.toml", "--out", "o", "--pressures-kpa", "40,20"], ["--pressures-kpa", "ascending"], 2),
    (["design-study", "d.toml", "--out", "o", "--object", "sphere:0.05"], ["--object", "sphere:0.05", "mm"], 2),
    (["design-study", "d.toml", "--out", "o", "--object", "cone:30"], ["--object", "cone:30", "sphere:D"], 2),
    (
        ["design-study", "d.toml", "--out", "o", "--engine", "sequential", "--address", "h:1"],
        ["--address", "--engine ray"],
        2,
    ),
    (["design-study", "d.toml", "--out", "o", "--max-mass-kg", "1e6"], ["--max-mass-kg", "1e6", "(0.001, 100] kg"], 2),
    # design-optimize
    (["design-optimize", "b.toml", "--out", "o", "--max-stress-kpa", "1500"], ["--param"], 2),
    (
        ["design-optimize", "b.toml", "--param", "wall=1:2", "--max-stress-kpa", "1", "--out", "o"],
        ["--param", "'wall'"],
        2,
    ),
    (
        ["design-optimize", "b.toml", "--param", "wall_thickness_mm=2:1", "--max-stress-kpa", "1", "--out", "o"],
        ["--param", "wall_thickness_mm", "lower bound"],
        2,
    ),
    (
        [
            "design-optimize",
            "b.toml",
            "--param",
            "n_ribs=6:9",
            "--max-stress-kpa",
            "1",
            "--pressure-kpa",
            "1000",
            "--out",
            "o",
        ],
        ["--pressure-kpa", "1000", "(0, 100] kPa"],
        2,
    ),
    (
        [
            "design-optimize",
            "{tmp}/missing.toml",
            "--param",
            "n_ribs=6:9",
            "--max-stress-kpa",
            "1500",
            "--out",
            "{tmp}/o",
        ],
        ["missing.toml", "cannot be read"],
        2,
    ),
    # fem-sweep
    (["fem-sweep", "--ball-depth-mm", "nan"], ["--ball-depth-mm", "nan", "(25, 165) mm"], 2),
    (["fem-sweep", "--spacing-mm", "30", "--ball-depth-mm", "0.04"], ["--ball-depth-mm", "0.04", "mm"], 2),
    (["fem-sweep", "--pressures-kpa", "1000000"], ["--pressures-kpa", "1000000", "(0, 100] kPa"], 2),
    (["fem-sweep", "--pressures-kpa", "60:5:5"], ["--pressures-kpa", "60:5:5"], 2),
    (["fem-sweep", "--pressures-kpa", "5,nan"], ["--pressures-kpa", "5,nan"], 2),
    (["fem-sweep", "--spacing-mm", "ten"], ["--spacing-mm", "ten", "mm"], 2),
    (["fem-sweep", "--spacing-mm", "30000"], ["--spacing-mm", "30000", "(25, 100] mm"], 2),
    (["fem-sweep", "--spacing-mm", "30", "--friction", "-0.1"], ["--friction", "-0.1", "[0, 5]"], 2),
    (["fem-sweep", "--spacing-mm", "30", "--friction", "1e3"], ["--friction", "1e3", "[0, 5]"], 2),
    (["fem-sweep", "--friction", "0.3"], ["--friction", "free"], 2),
    (["fem-sweep", "--ball", "free"], ["--ball", "free"], 2),
    (["fem-sweep", "--mesh", "huge"], ["--mesh", "huge"], 2),
    (["fem-sweep", "--stall-iterations", "-1"], ["--stall-iterations", "-1", "0..25"], 2),
    (["fem-sweep", "--out", "{under}/free.csv"], ["{file}", "is a file"], 1),
    (["fem-sweep", "--out", "{dir}"], ["{dir}", "folder"], 1),
    (["fem-sweep", "--out", "{tmp}/free.csv", "--vtu", "{under}/free.vtu"], ["{file}", "is a file"], 1),
    # material-curves
    (["material-curves", "--max-stretch", "1e9"], ["--max-stretch", "1e9", "(1, 10]"], 2),
    (["material-curves", "--max-stretch", "1"], ["--max-stretch", "1", "(1, 10]"], 2),
    (["material-curves", "--max-stretch", "nan"], ["--max-stretch", "nan"], 2),
    (["material-curves", "--out", "{file}"], ["{file}", "is a file"], 1),
    (["material-curves", "--out", "{foreign}"], ["--out", "notes.txt"], 2),
    # fingertip
    (["fingertip", "--young-modulus-mpa", "1e6"], ["--young-modulus-mpa", "1e6", "[0.01, 100] MPa"], 2),
    (["fingertip", "--young-modulus-mpa", "0"], ["--young-modulus-mpa", "0", "MPa"], 2),
    (["fingertip", "--max-load-n-per-mm", "100"], ["--max-load-n-per-mm", "100", "(0, 5] N/mm"], 2),
    (["fingertip", "--max-load-n-per-mm", "-1"], ["--max-load-n-per-mm", "-1", "N/mm"], 2),
    (["fingertip", "--n-loads", "1"], ["--n-loads", "1", "2..1001"], 2),
    (["fingertip", "--n-loads", "2.5"], ["--n-loads", "2.5"], 2),
    (["fingertip", "--force-balance", "magic"], ["--force-balance", "magic"], 2),
    (["fingertip", "--out", "{under}"], ["{file}", "is a file"], 1),
    # fit-fingertip-pad
    (["fit-fingertip-pad", "--initial-pressure-kpa", "-1"], ["--initial-pressure-kpa", "-1", "[0, 100] kPa"], 2),
    (["fit-fingertip-pad", "--initial-pressure-kpa", "10000"], ["--initial-pressure-kpa", "10000", "kPa"], 2),
    (["fit-fingertip-pad", "--max-load-n", "0"], ["--max-load-n", "0", "(0, 1000] N"], 2),
    (["fit-fingertip-pad", "--n-loads", "3"], ["--n-loads", "3", "6..200"], 2),
    (["fit-fingertip-pad", "--young-modulus-mpa", "1e7"], ["--young-modulus-mpa", "1e7", "MPa"], 2),
    (["fit-fingertip-pad", "--out-dir", "{under}"], ["{file}", "is a file"], 1),
    # fingertip-validation
    (["fingertip-validation", "--out", "{under}"], ["{file}", "is a file"], 1),
    (["fingertip-validation", "--mesh", "fine"], ["--mesh"], 2),
]


@pytest.fixture
def places(tmp_path):
    """The paths the table refers to."""
    (tmp_path / "a_file").write_text("a regular file")
    (tmp_path / "empty").mkdir()
    (tmp_path / "binary.json").write_bytes(bytes(range(128, 256)))
    foreign = tmp_path / "user_folder"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("the user's notes")
    return {
        "tmp": str(tmp_path),
        "file": str(tmp_path / "a_file"),
        "under": str(tmp_path / "a_file" / "out"),
        "dir": str(tmp_path / "empty"),
        "binary": str(tmp_path / "binary.json"),
        "foreign": str(foreign),
    }


def _snapshot(root):
    return sorted((str(p.relative_to(root)), p.read_bytes() if p.is_file() else None) for p in root.rglob("*"))


@pytest.mark.parametrize(("argv", "words", "status"), CASES, ids=[" ".join(c[0]) for c in CASES])
def test_bad_input_gets_one_line_naming_it_and_the_documented_status(argv, words, status, places, tmp_path, capsys):
    """Each bad value ends the command with its status (2 bad input, 1 I/O) and one stderr line
    that names the flag, the value as typed and the range in the flag's unit, before anything is
    computed or written (the test folder is byte-for-byte unchanged)."""
    before = _snapshot(tmp_path)
    argv = [a.format(**places) for a in argv]
    assert cli.main(argv) == status
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert lines[0].startswith(f"softgrip {argv[0]}: error:" if argv[0] in cli.COMMANDS else "softgrip: error:")
    for word in words:
        assert word.format(**places) in lines[0], lines[0]
    assert _snapshot(tmp_path) == before


def test_every_command_is_in_the_table():
    """The table covers every subcommand of the CLI."""
    assert {argv[0] for argv, _, _ in CASES if argv[0] in cli.COMMANDS} == set(cli.COMMANDS)


def test_fem_pressure_ceiling_is_the_actuation_ceiling():
    """fem-sweep's --pressures-kpa ceiling restates the actuation's (the FEM layer may not import it):
    the two must agree exactly."""
    assert sweep_command.MAX_PRESSURE_KPA * units.KPA == MAX_PRESSURE_LIMIT_PA


def _failing_command(monkeypatch, exc: BaseException) -> None:
    """Make ``softgrip material-curves`` raise ``exc`` as soon as it runs."""
    from softgrip_env.fem import material_command

    def run(args: types.SimpleNamespace) -> int:
        raise exc

    monkeypatch.setattr(material_command, "run_from_args", run)


@pytest.mark.parametrize(
    ("exc", "status", "words"),
    [
        (KeyboardInterrupt(), 130, ["interrupted"]),
        (OSError(errno.ENOSPC, "No space left on device", "/data/out/lift.json"), 1, ["/data/out/lift.json", "space"]),
        (PermissionError(errno.EACCES, "Permission denied", "/data/out"), 1, ["/data/out", "Permission denied"]),
        (SimulationUnstable("Nan, Inf or huge value in QACC at t=0.1 s"), 1, ["diverged", "QACC"]),
        (ValueError("pressure_pa=-5.0 is invalid"), 2, ["pressure_pa=-5.0"]),
        (ZeroDivisionError("float division by zero"), 1, ["ZeroDivisionError", "division", "--debug"]),
        (RuntimeError("line one\nline two"), 1, ["RuntimeError", "line one line two", "--debug"]),
    ],
)
def test_the_boundary_reports_each_failure_in_one_line_with_its_status(monkeypatch, capsys, exc, status, words):
    """Ctrl-C is 130, I/O errors name the path and the cause with 1, a divergence is one line with 1,
    bad values 2, anything else its type, message and the --debug hint with 1; never a traceback."""
    _failing_command(monkeypatch, exc)
    monkeypatch.delenv(cli.DEBUG_ENV, raising=False)
    assert cli.main(["material-curves"]) == status
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    for word in words:
        assert word in err, err


@pytest.mark.parametrize("how", ["top-level flag", "command flag", "environment"])
def test_debug_lets_the_exception_through_for_its_traceback(monkeypatch, how):
    """--debug before or after the command, or SOFTGRIP_DEBUG=1, re-raises the original exception
    (Python then prints its traceback) instead of the one-line report."""
    _failing_command(monkeypatch, ZeroDivisionError("float division by zero"))
    monkeypatch.delenv(cli.DEBUG_ENV, raising=False)
    argv = {"top-level flag": ["--debug", "material-curves"], "command flag": ["material-curves", "--debug"]}.get(
        how, ["material-curves"]
    )
    if how == "environment":
        monkeypatch.setenv(cli.DEBUG_ENV, "1")
    with pytest.raises(ZeroDivisionError):
        cli.main(argv)
