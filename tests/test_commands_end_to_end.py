"""The ``softgrip`` commands end to end, as a user runs them, on the shipped data.

Each test runs one command through :func:`softgrip_env.cli.main` into a temporary folder and checks
the physical result it reports against the numbers the README and the FEM sweeps state.
"""

from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh

from softgrip_env import paths
from softgrip_env.calibration.data import read_sweep
from softgrip_env.calibration.fit import SweepCase, SweepSimulator
from softgrip_env.cli import main
from softgrip_env.mjcf.actuation import FINGER_MODELS, load_actuation_file
from softgrip_env.mjcf.builder import SCENES

SWEEPS = ("free.csv", "ball_rs30.csv", "ball_rs35.csv", "ball_rs40.csv")
FEM_ONSET_KPA = {"30": 20.0, "35": 35.0, "40": 45.0}
"""First pressure with contact in the shipped FEM ball sweeps (kPa), at RS 30 / 35 / 40 mm."""


def test_softgrip_pick_up_lifts_the_foam_ball_against_gravity_and_not_the_steel_one(tmp_path, capsys):
    """20 kPa, RS 30 mm, gravity on: the LiftingBall task's foam ball (6.5 g) rides the 30 mm mount
    travel (within 2 mm: the mount servo's sag under load and the grip's slip); the paper's 5 N steel
    ball stays down, because the grip's friction capacity is below its weight."""
    assert main(["pick-up", "--no-video", "--out", str(tmp_path / "foam")]) == 0
    foam = json.loads((tmp_path / "foam" / "lift.json").read_text())
    assert foam["gravity"] and foam["lifted"] and foam["ball_lift_mm"] == pytest.approx(30.0, abs=2.0)
    for name in ("lift_timeseries.csv", "lift_plots.png", "report.md", "manifest.json"):
        assert (tmp_path / "foam" / name).stat().st_size > 0, name
    argv = ["pick-up", "--no-video", "--ball-density-kg-m3", "7850", "--out", str(tmp_path / "steel")]
    assert main(argv) == 0
    steel = json.loads((tmp_path / "steel" / "lift.json").read_text())
    assert not steel["lifted"] and steel["grip_friction_capacity_n"] < steel["ball_weight_n"]


def test_softgrip_study_static_ball_with_the_fem_backend_reads_the_shipped_sweeps(tmp_path, capsys):
    """The FEM backend on the shipped sweeps reports the FEM's own contact onsets and 36 cases."""
    argv = ["study", "static-ball", "--backend", "fem", "--fem-sweeps", str(paths.sweeps_dir()), "--out", str(tmp_path)]
    assert main(argv) == 0
    assert json.loads((tmp_path / "contact_onset.json").read_text()) == FEM_ONSET_KPA
    with (tmp_path / "results.csv").open() as f:
        assert len(list(csv.DictReader(f))) == 36


def test_softgrip_calibrate_fits_the_chain_to_the_shipped_sweeps(tmp_path, capsys):
    """A fit from the physical estimate to the four shipped sweeps writes a fitted file whose fingers,
    simulated again here, follow the FEM's free tip within the fit's tolerance (2 % of the FEM's
    largest tip displacement) and touch the ball at the FEM's onset pressures."""
    out = tmp_path / "chain.json"
    argv = ["calibrate", "--finger-model", "chain", "--out", str(out)]
    for name in SWEEPS:
        argv += ["--sweep", str(paths.sweeps_dir() / name)]
    assert main(argv) == 0
    params = load_actuation_file(out)
    sweeps = [read_sweep(paths.sweeps_dir() / name) for name in SWEEPS]
    cases = [SweepCase(spacing_m=s.spacing_m, pressure_pa=s.pressure_pa) for s in sweeps]
    simulated = SweepSimulator("chain", cases).run([params])[0]
    free, free_sim = sweeps[0], simulated[0]
    tip_ref_m = float(np.linalg.norm(free.tip_disp_m[:, [0, 2]], axis=1).max())
    error_m = np.linalg.norm((free_sim.tip_disp_m - free.tip_disp_m)[:, [0, 2]], axis=1)
    assert error_m.max() <= 0.02 * tip_ref_m
    for sweep, sim in zip(sweeps[1:], simulated[1:], strict=True):
        onset_kpa = sweep.pressure_pa[np.argmax(sim.contact_force_n > 0)] / 1e3
        assert onset_kpa == FEM_ONSET_KPA[f"{sweep.spacing_m * 1e3:g}"]
    assert out.with_suffix(".png").stat().st_size > 0


def test_softgrip_build_assets_regenerates_the_checked_in_models_and_meshes(tmp_path, capsys):
    """build-assets writes the files under assets/softgrip/: every scene compiles to the checked-in
    scene's model (the compiled arrays compared exactly, not the XML text, which changes between MuJoCo
    versions), and every mesh has the checked-in vertices and faces."""
    assert main(["build-assets", "--out", str(tmp_path)]) == 0
    shipped = paths.assets_dir() / "softgrip"
    scenes = sorted(p.name for p in tmp_path.glob("*.xml"))
    meshes = sorted(p.name for p in (tmp_path / "meshes").iterdir())
    expected = sorted(f"{scene}_{fm}.xml" for scene in SCENES for fm in FINGER_MODELS)  # every scene x model
    assert scenes == sorted(p.name for p in shipped.glob("*.xml")) == expected
    assert meshes == sorted(p.name for p in (shipped / "meshes").iterdir())
    fields = ("body_pos", "body_mass", "geom_size", "jnt_stiffness", "dof_damping", "actuator_gainprm", "flex_vert")
    for name in scenes:
        new, old = (mujoco.MjModel.from_xml_path(str(d / name)) for d in (tmp_path, shipped))
        for f in fields:
            np.testing.assert_array_equal(getattr(new, f), getattr(old, f), err_msg=f"{name}: {f}")
    for name in meshes:
        new_mesh, old_mesh = (trimesh.load(d / "meshes" / name, process=False) for d in (tmp_path, shipped))
        np.testing.assert_array_equal(new_mesh.vertices, old_mesh.vertices, err_msg=name)
        np.testing.assert_array_equal(new_mesh.faces, old_mesh.faces, err_msg=name)


def _fem_row_at(path, pressure_kpa: float) -> dict[str, float]:
    """The shipped FEM sweep's row at ``pressure_kpa`` (columns as written: mm, N, kPa)."""
    with path.open(newline="") as fh:
        (row,) = [r for r in csv.DictReader(fh) if float(r["pressure_kpa"]) == pressure_kpa]
    return {k: float(v) for k, v in row.items() if k != "case"}


def test_softgrip_lift_reports_the_papers_quantities_for_both_load_cases(tmp_path, capsys):
    """``softgrip lift`` (20 kPa, RS 30 mm, chain, no video), the README's main job, states the paper's
    quantities in lift.json, report.md and the time series, with physically sensible values:

    - no gravity (the paper's static case): MuJoCo and FEM both lift the ball (the plate carries
      nothing), it rises straight up (average displacement = rise: the grip is three-fold symmetric),
      the rise is within a factor of 2.5 of the FEM's tens of micrometres (the chain is fitted to the tip
      motion and contact onset, not to this second-order rise, which is set by where on the ball the
      fingertips touch to a few hundredths of a millimetre: measured 1.8x with the chain's former hinge
      layout, chain_v4.json, and 2.1x with chain_v5.json), and the fingers' maximum deformation
      is within 1.05 mm of the FEM's: twice the fit's free-tip tolerance (2 % of the FEM's 26.2 mm tip
      at 60 kPa), the tip fit plus the different surface samples (chain link points against FEM nodes);
    - with gravity: neither lifts the 50 mm steel ball, and in MuJoCo's settled grip the plate's force
      plus the fingers' vertical force equals the closed-form weight rho g pi d^3 / 6 = 5.04 N within
      0.1 % (static equilibrium; the ball creeps at under 1 um/s);
    - the FEM columns are the shipped sweeps' 20 kPa rows, not a rerun.
    """
    assert main(["lift", "--no-video", "--out", str(tmp_path)]) == 0
    for name in ("lift_timeseries.csv", "lift_plots.png", "report.md", "manifest.json"):
        assert (tmp_path / name).stat().st_size > 0, name
    doc = json.loads((tmp_path / "lift.json").read_text())
    assert (doc["pressure_kpa"], doc["spacing_mm"], doc["finger_model"]) == (20.0, 30.0, "chain")
    fem_files = {"no_gravity": paths.sweeps_dir() / "free_ball_rs30.csv"}
    fem_files["gravity"] = paths.sweeps_dir() / "physical" / "free_ball_rs30.csv"
    for case, path in fem_files.items():
        fem, want = doc["load_cases"][case]["fem"], _fem_row_at(path, 20.0)
        for key, column in [
            ("ball_rise_mm", "ball_rise_mm"),
            ("ball_avg_displacement_mm", "ball_avg_displacement_mm"),
            ("ball_plate_force_n", "ball_plate_force_n"),
            ("finger_max_deformation_mm", "max_total_deformation_mm"),
        ]:
            assert fem[key] == pytest.approx(want[column], rel=1e-9), (case, key)  # copied, not recomputed

    paper_mj, paper_fem = doc["load_cases"]["no_gravity"]["mujoco"], doc["load_cases"]["no_gravity"]["fem"]
    assert paper_mj["lifted"] and paper_fem["lifted"] and paper_mj["ball_plate_force_n"] == 0.0
    assert paper_mj["contact_force_per_finger_n"] > 0.0  # only the fingers can have moved it
    assert paper_mj["ball_avg_displacement_mm"] == pytest.approx(paper_mj["ball_rise_mm"], rel=1e-3)
    assert paper_fem["ball_rise_mm"] / 2.5 < paper_mj["ball_rise_mm"] < 2.5 * paper_fem["ball_rise_mm"]
    deformation_tol_mm = 2 * 0.02 * 26.23  # 2 x the fit's free-tip tolerance (mm)
    assert abs(paper_mj["finger_max_deformation_mm"] - paper_fem["finger_max_deformation_mm"]) < deformation_tol_mm

    grav_mj, grav_fem = doc["load_cases"]["gravity"]["mujoco"], doc["load_cases"]["gravity"]["fem"]
    assert not grav_mj["lifted"] and not grav_fem["lifted"]
    weight_n = 7850.0 * 9.81 * math.pi * 0.050**3 / 6.0  # the paper's steel ball; MuJoCo's default g
    assert grav_mj["ball_speed_at_end_mm_s"] < 1e-3
    assert grav_mj["ball_plate_force_n"] + grav_mj["fingers_lift_force_n"] == pytest.approx(weight_n, rel=1e-3)
    # the README's lifting-ball row quotes this run, to the digits it gives
    readme = " ".join((Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8").split())
    rise = re.search(r"without gravity the fingers lift the ball (\d+\.\d+) mm off the plate", readme)
    plate = re.search(r"\(MuJoCo (\d+\.\d+) N of its [\d.]+ N weight on the plate", readme)
    assert rise and plate, "the README's lifting-ball row is missing"
    for quoted, value in ((rise.group(1), paper_mj["ball_rise_mm"]), (plate.group(1), grav_mj["ball_plate_force_n"])):
        assert f"{value:.{len(quoted.split('.')[1])}f}" == quoted

    with (tmp_path / "lift_timeseries.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    for case, summary in (("no_gravity", paper_mj), ("gravity", grav_mj)):
        last = [r for r in rows if r["load_case"] == case][-1]
        assert float(last["pressure_cmd_kpa"]) == 20.0
        assert float(last["ball_dz_mm"]) == pytest.approx(summary["ball_rise_mm"], abs=1e-6)  # 6 decimals
        assert float(last["finger_max_deformation_mm"]) == pytest.approx(
            summary["finger_max_deformation_mm"],
            abs=1e-4,  # written to 4 decimals
        )
    report = (tmp_path / "report.md").read_text()
    for quantity in ("ball rise (mm", "ball average displacement (mm)", "finger maximum deformation (mm)"):
        assert quantity in report, quantity
    (lifted_line,) = [line for line in report.splitlines() if line.startswith("| lifted")]
    assert [c.strip() for c in lifted_line.strip("|").split("|")[1:]] == ["yes", "yes", "no", "no"]
