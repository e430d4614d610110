"""The ``fem-sweep`` and ``material-curves`` command glue (argument parsing, files, exit codes)."""

from __future__ import annotations

import argparse
import subprocess
import sys

import numpy as np
import pytest

from softgrip_env.cli import main as cli_main
from softgrip_env.fem import material_command, sweep_command


def _parse(module, argv):
    parser = argparse.ArgumentParser()
    module.add_arguments(parser)
    return parser.parse_args(argv)


def test_pressure_ranges_include_their_stop_value():
    """``5:60:5`` is the paper's twelve pressures; comma lists pass through."""
    assert sweep_command.parse_pressures_kpa("5:60:5") == tuple(float(p) for p in range(5, 61, 5))
    assert sweep_command.parse_pressures_kpa("2.5,5, 10") == (2.5, 5.0, 10.0)


@pytest.mark.parametrize("text", ["5:60", "60:5:5", "5:60:0", "a,b", "10,5", "0,5", ""])
def test_malformed_pressures_raise_value_error_naming_the_flag(text):
    """Bad pressure specifications are rejected with the flag's name in the message."""
    with pytest.raises(ValueError, match="--pressures-kpa"):
        sweep_command.parse_pressures_kpa(text)


def test_spacing_is_free_or_a_positive_number():
    """``free`` means no ball; numbers are millimetres; anything else names the flag."""
    assert sweep_command.parse_spacing_mm("free") is None
    assert sweep_command.parse_spacing_mm("35") == 35.0
    with pytest.raises(ValueError, match="--spacing-mm"):
        sweep_command.parse_spacing_mm("-3")


def test_default_output_names_follow_the_shipped_files():
    """free.csv for free bending, ball_rs<RS>.csv against the ball."""
    a = sweep_command.config_from_args(_parse(sweep_command, []))
    b = sweep_command.config_from_args(_parse(sweep_command, ["--spacing-mm", "35"]))
    assert sweep_command.default_out_path(a).name == "free.csv"
    assert sweep_command.default_out_path(b).name == "ball_rs35.csv"
    assert b.radial_spacing_m == pytest.approx(0.035)


def test_free_ball_output_name_and_load_case_folder():
    """``--ball free`` writes free_ball_rs<RS>.csv, under the load case's folder."""
    c = sweep_command.config_from_args(_parse(sweep_command, ["--spacing-mm", "30", "--ball", "free"]))
    assert c.case == "free_ball"
    assert sweep_command.default_out_path(c).parts[-2:] == ("paper", "free_ball_rs30.csv")


def test_load_case_sets_the_switches_and_each_switch_overrides_it():
    """``--load-case physical`` turns on self-contact, gravity and the base plate; a single
    ``--no-gravity`` turns off only gravity, which makes the case ``custom``."""
    phys = sweep_command.config_from_args(_parse(sweep_command, ["--load-case", "physical", "--spacing-mm", "30"]))
    assert (phys.self_contact, phys.gravity, phys.base_plate) == (True, True, True)
    assert phys.load_case == "physical"
    paper = sweep_command.config_from_args(_parse(sweep_command, []))
    assert (paper.self_contact, paper.gravity, paper.base_plate, paper.load_case) == (False, False, False, "paper")
    custom = sweep_command.config_from_args(
        _parse(sweep_command, ["--load-case", "physical", "--no-gravity", "--spacing-mm", "30"])
    )
    assert (custom.self_contact, custom.gravity, custom.base_plate) == (True, False, True)
    assert custom.load_case == "custom"
    assert custom.to_dict()["load_case"] == "custom"


def test_the_solver_guards_reach_the_config_and_the_shipped_rs40_specs_use_them():
    """``--stall-iterations``, ``--secant-retry`` and ``--self-contact-search`` reach the sweep's
    configuration (and so its fingerprint, each only when not at its default); the shipped
    physical RS 40 mm specs run with all three, the other shipped sweeps with none, so their
    fingerprints stay those they were solved with."""
    from softgrip_env.fem.shipped import shipped_set

    plain = sweep_command.config_from_args(_parse(sweep_command, ["--load-case", "physical", "--spacing-mm", "40"]))
    guarded = sweep_command.config_from_args(
        _parse(
            sweep_command,
            [
                "--load-case",
                "physical",
                "--spacing-mm",
                "40",
                "--stall-iterations",
                "3",
                "--secant-retry",
                "--self-contact-search",
                "robust",
            ],
        )
    )
    assert (guarded.newton.stall_iterations, guarded.newton.secant_retry, guarded.self_contact_search) == (
        3,
        True,
        "robust",
    )
    assert (plain.newton.stall_iterations, plain.newton.secant_retry, plain.self_contact_search) == (
        0,
        False,
        "nearest-4",
    )
    assert "self_contact_search" not in plain.to_dict() and "self_contact_search" in guarded.to_dict()
    for spec in shipped_set("physical") + shipped_set("paper"):
        hard = spec.load_case == "physical" and spec.spacing_mm == 40.0
        c = spec.config()
        assert (c.newton.stall_iterations > 0, c.newton.secant_retry, c.self_contact_search == "robust") == (
            hard,
            hard,
            hard,
        ), spec
    rs40 = next(s for s in shipped_set("physical") if s.spacing_mm == 40.0 and s.ball == "bonded")
    assert rs40.config().fingerprint() == guarded.fingerprint()


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["--ball", "free"], "--ball"),
        (["--ball-depth-mm", "40"], "--ball-depth-mm"),
        (["--friction", "0.3"], "--friction"),
    ],
)
def test_ball_options_without_a_ball_are_refused_by_name(argv, flag):
    """Options that only apply to a ball case name themselves when given for free bending,
    instead of being silently ignored."""
    with pytest.raises(ValueError, match=flag):
        sweep_command.config_from_args(_parse(sweep_command, argv))


def test_bad_arguments_exit_with_status_2_and_write_nothing(tmp_path, capsys):
    """An invalid spacing is reported on stderr, no file appears, the status is 2."""
    out = tmp_path / "x.csv"
    assert cli_main(["fem-sweep", "--spacing-mm", "ten", "--out", str(out), "--quiet"]) == 2
    assert "--spacing-mm" in capsys.readouterr().err
    assert not out.exists()


def test_fem_sweep_command_writes_csv_json_and_vtu(tmp_path):
    """One coarse-mesh pressure of the real finger: CSV, JSON sidecar and VTU are written and
    the checkpoint is removed after success."""
    out = tmp_path / "free.csv"
    vtu = tmp_path / "free.vtu"
    args = _parse(
        sweep_command,
        ["--mesh", "coarse", "--pressures-kpa", "2", "--out", str(out), "--vtu", str(vtu), "--quiet"],
    )
    assert sweep_command.run_from_args(args) == 0
    lines = out.read_text().splitlines()
    assert len(lines) == 2 and lines[1].startswith("free,,2,")
    assert out.with_suffix(".json").exists() and vtu.stat().st_size > 0
    assert not (tmp_path / "free.csv.checkpoint.npz").exists()
    import meshio

    m = meshio.read(vtu)
    assert m.point_data["displacement_m"].shape[1] == 3
    assert np.max(np.abs(m.point_data["displacement_m"][:, 0])) > 0


def test_material_curves_command_writes_the_plot_and_the_table(tmp_path):
    """PNG plus a CSV whose uniaxial column starts at zero stress at stretch 1."""
    pytest.importorskip("matplotlib")
    args = _parse(material_command, ["--out", str(tmp_path), "--max-stretch", "2.5"])
    assert material_command.run_from_args(args) == 0
    assert (tmp_path / "material_curves.png").stat().st_size > 1000
    rows = (tmp_path / "material_curves.csv").read_text().splitlines()
    assert rows[0].startswith("stretch,uniaxial_nominal_stress_kpa")
    first = [float(v) for v in rows[1].split(",")]
    assert first[0] == 1.0 and all(v == 0.0 for v in first[1:])


def test_command_modules_import_without_the_fem_stack():
    """The CLI imports the command glue to build its parser; that must not load scikit-fem,
    meshio, pypardiso or matplotlib (they are optional extras)."""
    code = (
        "import sys; import softgrip_env.fem.sweep_command, softgrip_env.fem.material_command; "
        "heavy = ('skfem', 'meshio', 'pypardiso', 'matplotlib'); "
        "bad = [m for m in heavy if m in sys.modules]; print(bad); sys.exit(1 if bad else 0)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
