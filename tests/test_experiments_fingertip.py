"""Claims about the fingertip study (paper Figs. 5-7): its arrays, its files and its command."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import re

import numpy as np
import pytest

import softgrip_env
from softgrip_env.analytical.fluid_finger import FluidFinger, ForceBalance, solve_loaded_state
from softgrip_env.cli import main as cli_main
from softgrip_env.experiments import fingertip
from softgrip_env.experiments.fingertip import (
    CSV_COLUMNS,
    FingertipStudyConfig,
    run_fingertip_study,
    write_fingertip_outputs,
)
from softgrip_env.units import MM, MPA


@pytest.fixture(scope="module")
def coarse_study():
    return run_fingertip_study(FingertipStudyConfig.coarse())


@pytest.fixture(scope="module")
def written(coarse_study, tmp_path_factory):
    """The coarse study written once, without plots (the plot test draws its own)."""
    out_dir = tmp_path_factory.mktemp("fingertip")
    return out_dir, write_fingertip_outputs(coarse_study, out_dir, plots=False)


def test_coarse_study_covers_the_paper_pressures_from_zero_load(coarse_study):
    """The study spans the paper's four initial pressures (0-0.02 N/mm^2) and loads from zero, where
    width and deflection vanish, to the documented 0.5 N/mm; arrays are [pressure, load]."""
    config = coarse_study.config
    assert config.initial_pressures_pa == fingertip.PAPER_INITIAL_PRESSURES_PA
    assert coarse_study.semi_contact_width_m.shape == (4, config.n_loads)
    assert coarse_study.loads_n_per_m[0] == 0.0
    assert coarse_study.loads_n_per_m[-1] == pytest.approx(0.5 / MM, rel=1e-15)
    assert np.all(coarse_study.semi_contact_width_m[:, 0] == 0.0)
    assert np.all(coarse_study.vertical_deflection_m[:, 0] == 0.0)


def test_study_table_shows_the_paper_trends_at_every_nonzero_load(coarse_study):
    """Figs. 5-7: down each load column, width and deflection fall and stress rises with initial pressure."""
    assert np.all(np.diff(coarse_study.semi_contact_width_m[:, 1:], axis=0) < 0.0)
    assert np.all(np.diff(coarse_study.vertical_deflection_m[:, 1:], axis=0) < 0.0)
    assert np.all(np.diff(coarse_study.wall_stress_pa, axis=0) > 0.0)


def test_study_entries_are_the_model_solutions(coarse_study):
    """Each entry is the loaded-state solution of the model for that pressure and load (same finger and
    balance); tolerance 1e-12 relative: the same deterministic solve, only the call path differs."""
    i, j = 2, 3
    state = solve_loaded_state(
        coarse_study.config.finger,
        initial_pressure_pa=coarse_study.initial_pressures_pa[i],
        load_n_per_m=coarse_study.loads_n_per_m[j],
    )
    assert coarse_study.semi_contact_width_m[i, j] == pytest.approx(state.semi_contact_width_m, rel=1e-12)
    assert coarse_study.wall_stress_pa[i, j] == pytest.approx(state.wall_stress_pa, rel=1e-12)


def test_csv_has_the_documented_columns_and_round_trips_to_the_study_in_si(coarse_study, written):
    """fingertip.csv has exactly the five documented columns (initial pressure, load, semi contact width,
    vertical deflection, wall stress), one row per (pressure, load), in MPa, N/mm and mm;
    converted back to SI the values equal the study arrays to 1e-11 (12 significant digits written)."""
    out_dir, _ = written
    with open(out_dir / fingertip.CSV_NAME, newline="") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == (
        "initial_pressure_mpa",
        "load_n_per_mm",
        "semi_contact_width_mm",
        "vertical_deflection_mm",
        "wall_stress_mpa",
    )
    assert tuple(rows[0]) == CSV_COLUMNS
    data = np.array(rows[1:], dtype=float)
    n_p, n_l = coarse_study.semi_contact_width_m.shape
    assert data.shape == (n_p * n_l, 5)
    np.testing.assert_allclose(data[:, 0] * MPA, np.repeat(coarse_study.initial_pressures_pa, n_l), rtol=1e-11)
    np.testing.assert_allclose(data[:, 1] / MM, np.tile(coarse_study.loads_n_per_m, n_p), rtol=1e-11)
    np.testing.assert_allclose(data[:, 2] * MM, coarse_study.semi_contact_width_m.ravel(), rtol=1e-11)
    np.testing.assert_allclose(data[:, 3] * MM, coarse_study.vertical_deflection_m.ravel(), rtol=1e-11)
    np.testing.assert_allclose(data[:, 4] * MPA, coarse_study.wall_stress_pa.ravel(), rtol=1e-11)


def test_manifest_records_config_version_commit_and_wall_time(coarse_study, written):
    """manifest.json holds the SI configuration (enough to rebuild it), the package version, the git
    commit (40 hex digits, or null outside a checkout) and a positive wall time."""
    out_dir, _ = written
    manifest = json.loads((out_dir / fingertip.MANIFEST_NAME).read_text())
    config = manifest["config"]
    rebuilt = FingertipStudyConfig(
        finger=FluidFinger(**config["finger"]),
        initial_pressures_pa=tuple(config["initial_pressures_pa"]),
        max_load_n_per_m=config["max_load_n_per_m"],
        n_loads=config["n_loads"],
        force_balance=config["force_balance"],
    )
    assert rebuilt == coarse_study.config
    assert manifest["package_version"] == softgrip_env.__version__
    assert manifest["git_commit"] is None or re.fullmatch(r"[0-9a-f]{40}", manifest["git_commit"])
    assert manifest["wall_time_s"] > 0.0


def test_manifest_lists_exactly_the_files_written(written, tmp_path):
    """Without plots the manifest lists the CSV and itself only, and they are the folder's files; with
    plots it lists the three figures as well."""
    out_dir, _ = written
    manifest = json.loads((out_dir / fingertip.MANIFEST_NAME).read_text())
    assert sorted(manifest["files"]) == sorted([fingertip.CSV_NAME, fingertip.MANIFEST_NAME])
    assert sorted(manifest["files"]) == sorted(p.name for p in out_dir.iterdir())
    pytest.importorskip("matplotlib")
    small = run_fingertip_study(FingertipStudyConfig(initial_pressures_pa=(0.0,), n_loads=2))
    write_fingertip_outputs(small, tmp_path, plots=True)
    manifest = json.loads((tmp_path / fingertip.MANIFEST_NAME).read_text())
    assert sorted(manifest["files"]) == sorted(p.name for p in tmp_path.iterdir())
    assert set(fingertip.FIGURE_NAMES.values()) <= set(manifest["files"])


def test_writing_leaves_no_temporary_files_and_replaces_old_outputs(coarse_study, tmp_path):
    """Every file is written through a temporary file and os.replace: after two writes the folder holds
    exactly the named outputs, and the second write replaced the first (different n_loads)."""
    write_fingertip_outputs(coarse_study, tmp_path, plots=False)
    other = run_fingertip_study(dataclasses.replace(coarse_study.config, n_loads=3))
    write_fingertip_outputs(other, tmp_path, plots=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([fingertip.CSV_NAME, fingertip.MANIFEST_NAME])
    n_rows = len((tmp_path / fingertip.CSV_NAME).read_text().splitlines()) - 1
    assert n_rows == 3 * len(other.initial_pressures_pa)


def test_figures_5_to_7_are_written_as_png(tmp_path):
    """The three figures (width, deflection, stress against load) are PNG files named after the paper's
    figure numbers. Uses a two-pressure, three-load study to keep the drawing quick."""
    pytest.importorskip("matplotlib")
    config = FingertipStudyConfig(initial_pressures_pa=(0.0, 0.02 * MPA), n_loads=3)
    paths = fingertip.plot_fingertip_figures(run_fingertip_study(config), tmp_path)
    assert sorted(p.name for p in paths.values()) == sorted(fingertip.FIGURE_NAMES.values())
    for path in paths.values():
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(fingertip.FIGURE_NAMES.values())


def test_command_writes_the_study_and_returns_zero(tmp_path, capsys):
    """`softgrip fingertip --out DIR` (through add_arguments and run_from_args) writes the CSV and the
    manifest and exits 0; edge-unit options reach the SI config (E in MPa, load in N/mm)."""
    parser = argparse.ArgumentParser()
    fingertip.add_arguments(parser)
    args = parser.parse_args(
        [
            "--out",
            str(tmp_path),
            "--coarse",
            "--no-plots",
            "--young-modulus-mpa",
            "2",
            "--max-load-n-per-mm",
            "0.2",
        ]
    )
    assert fingertip.run_from_args(args) == 0
    manifest = json.loads((tmp_path / fingertip.MANIFEST_NAME).read_text())
    assert manifest["config"]["finger"]["young_modulus_pa"] == pytest.approx(2.0 * MPA, rel=1e-15)
    assert manifest["config"]["max_load_n_per_m"] == pytest.approx(0.2 / MM, rel=1e-15)
    assert (tmp_path / fingertip.CSV_NAME).is_file()
    assert "fingertip.csv" in capsys.readouterr().out


def test_command_defaults_to_outputs_fingertip_and_the_paper_balance():
    """Without options the command writes to outputs/fingertip with the paper's force balance."""
    parser = argparse.ArgumentParser()
    fingertip.add_arguments(parser)
    args = parser.parse_args([])
    assert args.out.as_posix() == "outputs/fingertip"
    assert ForceBalance(args.force_balance) is ForceBalance.PAPER


def test_command_reports_an_impossible_load_instead_of_crashing(tmp_path, capsys):
    """A load above the flag's range exits with status 2 and a message naming the flag, before
    anything is written."""
    argv = ["fingertip", "--out", str(tmp_path), "--coarse", "--no-plots", "--max-load-n-per-mm", "100"]
    assert cli_main(argv) == 2
    assert "--max-load-n-per-mm" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"n_loads": 1}, "n_loads"),
        ({"n_loads": 2.5}, "n_loads"),
        ({"max_load_n_per_m": 0.0}, "max_load_n_per_m"),
        ({"max_load_n_per_m": -1.0}, "max_load_n_per_m"),
        ({"initial_pressures_pa": ()}, "initial_pressures_pa"),
        ({"initial_pressures_pa": (0.0, -1.0)}, "initial_pressures_pa"),
    ],
)
def test_bad_study_config_raises_value_error_naming_the_field(kwargs, name):
    """Bad configuration values raise ValueError naming the field."""
    with pytest.raises(ValueError, match=name):
        FingertipStudyConfig(**kwargs)
