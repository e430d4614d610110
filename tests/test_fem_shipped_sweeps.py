"""The shipped FEM sweeps (calibration/fem_sweeps) reproduce the results Jo & Ngu (2024) state.

These tests read data files only (no FEM run). The expected values are the paper's stated
results (Jo & Ngu, IAES International Journal of Robotics and Automation, 2024): first contact at
20, 35 and 45 kPa with 5 kPa steps for RS 30, 35 and 40 mm; a maximum total deformation of
21.418 mm at 60 kPa and RS 40 mm; an average total deformation linear in pressure and equal for
all spacings up to 15 kPa; larger average deformation for larger spacing once in contact; higher
ball stress for smaller spacing.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from softgrip_env.fem.sweep import CSV_COLUMNS
from softgrip_env.provenance import read_provenance

SWEEPS = Path(__file__).resolve().parents[1] / "calibration" / "fem_sweeps"
FILES = {"free": "free.csv", 30: "ball_rs30.csv", 35: "ball_rs35.csv", 40: "ball_rs40.csv"}
ONSET_BRACKETS_KPA = {30: (15.0, 20.0), 35: (30.0, 35.0), 40: (40.0, 45.0)}


def _read(key) -> tuple[list[str], dict[str, np.ndarray]]:
    with open(SWEEPS / FILES[key], newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    cols = {}
    for i, name in enumerate(header):
        if name == "case":
            cols[name] = np.array([r[i] for r in body])
        else:
            cols[name] = np.array([float(r[i]) if r[i] != "" else np.nan for r in body])
    return header, cols


@pytest.mark.parametrize("key", list(FILES))
def test_shipped_sweep_has_the_agreed_columns_and_the_papers_twelve_pressures(key):
    """Header exactly as agreed with the calibration code; 5..60 kPa ascending in 5 kPa steps."""
    header, cols = _read(key)
    assert tuple(header) == CSV_COLUMNS
    assert np.allclose(cols["pressure_kpa"], np.arange(5, 61, 5))
    assert set(cols["case"]) == {"free" if key == "free" else "ball"}
    if key != "free":
        assert np.all(cols["spacing_mm"] == key)
    assert np.all(cols["tip_dy_mm"] == 0.0)  # symmetry half model


@pytest.mark.parametrize("key", list(FILES))
def test_shipped_sweep_has_a_provenance_sidecar_with_relative_paths_only(key):
    """The JSON sidecar names mesh, dofs, solver, timings, versions and the commit; no absolute paths."""
    path = (SWEEPS / FILES[key]).with_suffix(".json")
    meta = json.loads(path.read_text())
    assert meta["mesh"]["level"] == "default"
    assert meta["mesh"]["n_dofs"] > 10_000
    assert meta["solver"]["linear"]
    record = read_provenance(meta)  # the sidecar format 1 (nested "git") and 2 (flat record) alike
    assert record["git_commit"]
    assert record["versions"]["scikit-fem"]
    text = path.read_text()
    assert '"/' not in text and ":\\\\" not in text


@pytest.mark.parametrize("spacing", [30, 35, 40])
def test_first_contact_happens_in_the_papers_pressure_bracket(spacing):
    """Jo & Ngu: first contact at 20, 35, 45 kPa with 5 kPa steps, i.e. onset in (15, 20],
    (30, 35] and (40, 45] kPa for RS 30, 35, 40 mm; contact, once made, persists."""
    _, cols = _read(spacing)
    p, c = cols["pressure_kpa"], cols["in_contact"].astype(bool)
    lo, hi = ONSET_BRACKETS_KPA[spacing]
    assert not c[p <= lo].any()
    assert c[p >= hi].all()
    assert np.all(cols["contact_force_n"][~c] == 0.0) and np.all(cols["contact_force_n"][c] > 0.0)


def test_max_total_deformation_at_60kpa_and_rs40_is_the_papers_value_within_10_percent():
    """Jo & Ngu: 21.418 mm maximum total deformation at 60 kPa, RS 40 mm, fingers on the ball."""
    _, cols = _read(40)
    i = int(np.argmin(np.abs(cols["pressure_kpa"] - 60)))
    assert cols["in_contact"][i] == 1
    assert cols["max_total_deformation_mm"][i] == pytest.approx(21.418, rel=0.10)


@pytest.mark.parametrize("key", list(FILES))
def test_average_total_deformation_is_linear_in_pressure_up_to_15kpa(key):
    """Jo & Ngu: at 15 kPa and below the average total deformation grows linearly with pressure;
    a least-squares line through the 5, 10 and 15 kPa rows has R^2 >= 0.999."""
    _, cols = _read(key)
    m = cols["pressure_kpa"] <= 15
    p, u = cols["pressure_kpa"][m], cols["avg_total_deformation_mm"][m]
    slope, intercept = np.polyfit(p, u, 1)
    ss_res = np.sum((u - (slope * p + intercept)) ** 2)
    ss_tot = np.sum((u - u.mean()) ** 2)
    assert 1 - ss_res / ss_tot >= 0.999


@pytest.mark.parametrize("spacing", [30, 35, 40])
def test_average_deformation_equals_the_free_finger_before_contact(spacing):
    """Before the finger touches the ball, the ball changes nothing: every row without contact
    matches the free sweep (to 1e-6 relative; both are converged to |R| <= 1e-8 |f|)."""
    _, free = _read("free")
    _, ball = _read(spacing)
    before = ball["in_contact"] == 0
    assert before.sum() >= 3
    for col in ("avg_total_deformation_mm", "max_total_deformation_mm", "tip_dx_mm", "tip_dz_mm"):
        assert np.allclose(ball[col][before], free[col][before], rtol=1e-6, atol=1e-9)


def test_once_in_contact_a_larger_spacing_gives_a_larger_average_deformation():
    """Jo & Ngu: after contact, the average total deformation is larger for larger clearance."""
    avg = {rs: _read(rs)[1]["avg_total_deformation_mm"][-1] for rs in (30, 35, 40)}
    assert avg[30] < avg[35] < avg[40]


def test_at_a_given_pressure_a_smaller_spacing_gives_a_higher_average_ball_stress():
    """Jo & Ngu: smaller spacing grips harder: higher (average) ball stress at the same pressure,
    checked at 60 kPa where all three spacings are in contact. (The paper reports the ball's
    average von Mises stress; the peak contact pressure is not ordered the same way, because the
    finger meets the ball with a wider patch at RS 30 mm.)"""
    s = {rs: _read(rs)[1]["ball_stress_avg_kpa"][-1] for rs in (30, 35, 40)}
    assert s[30] > s[35] > s[40] > 0


# ---------------------------------------------------------------------- both load cases
LOAD_CASE_DIRS = {"paper": SWEEPS, "physical": SWEEPS / "physical"}
ALL_FILES = ("free", "ball_rs30", "ball_rs35", "ball_rs40", "free_ball_rs30", "free_ball_rs35", "free_ball_rs40")
SHIPPED = {"paper": ALL_FILES, "physical": ALL_FILES}
"""The files shipped per load case (calibration/README.md lists them)."""
SHIPPED_CASES = [(lc, name) for lc, names in SHIPPED.items() for name in names]


def _read_case(load_case: str, name: str) -> tuple[dict, dict[str, np.ndarray]]:
    path = LOAD_CASE_DIRS[load_case] / f"{name}.csv"
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    cols = {k: np.array([float(r[k]) if r[k] != "" else np.nan for r in rows]) for k in rows[0] if k != "case"}
    cols["case"] = np.array([r["case"] for r in rows])
    return json.loads(path.with_suffix(".json").read_text()), cols


@pytest.mark.parametrize(("load_case", "name"), SHIPPED_CASES)
def test_every_shipped_sweep_names_its_load_case_and_case(load_case, name):
    """Each of the seven sweeps of both load cases is shipped with the agreed columns, the
    twelve pressures, and a sidecar naming the load case, its switches and the ball mode."""
    meta, cols = _read_case(load_case, name)
    cfg = meta["config"]
    assert cfg["load_case"] == load_case
    assert cfg["self_contact"] is (load_case == "physical")
    assert (cfg["gravity_m_s2"] is not None) is (load_case == "physical")
    expected_case = "free" if name == "free" else ("free_ball" if name.startswith("free_ball") else "ball")
    assert set(cols["case"]) == {expected_case}
    assert np.allclose(cols["pressure_kpa"], np.arange(5, 61, 5))
    assert meta["mesh"]["level"] == "default"


@pytest.mark.parametrize("name", SHIPPED["physical"])
def test_physical_rib_walls_overlap_less_than_two_percent_of_their_thickness(name):
    """With self-contact the walls touch (from about 10 kPa) but never pass through each other:
    the remaining penalty overlap stays below 2 % of the 1 mm wall at every pressure. Under the 50
    mm ball the fingertips stay clear of the base plate, except at RS 40 mm and 60 kPa, where the
    finger, on the ball since 25 kPa, wraps far enough round it to touch the plate lightly: less than
    a tenth of the finger's force on the ball (measured 0.10 N against 1.59 N)."""
    meta, cols = _read_case("physical", name)
    t_mm = meta["config"]["geometry"]["wall_thickness_m"] * 1e3
    assert cols["self_contact_overlap_max_mm"].max() > 0
    assert cols["self_contact_overlap_max_mm"].max() < 0.02 * t_mm
    assert cols["min_rib_gap_mm"].min() > -0.02 * t_mm
    plate = cols["plate_contact_force_n"]
    if name.endswith("rs40"):
        assert np.all(plate[cols["pressure_kpa"] < 60] == 0.0)
        assert plate[-1] < 0.1 * cols["contact_force_n"][-1]
    else:
        assert np.all(plate == 0.0)


@pytest.mark.parametrize(
    ("load_case", "spacing"),
    [(lc, int(name[-2:])) for lc, name in SHIPPED_CASES if name.startswith("free_ball")],
)
def test_free_ball_is_at_rest_before_contact_and_only_contact_moves_it(load_case, spacing):
    """The free ball does not move before a finger touches it (without gravity nothing acts on
    it; with gravity it rests on the plate, which carries its weight, 5.04 N, sinking it by
    about 0.5 um); after contact it moves by the fingers' forces alone."""
    meta, cols = _read_case(load_case, f"free_ball_rs{spacing}")
    before = cols["in_contact"] == 0
    rise = cols["ball_rise_mm"]
    assert np.all(np.abs(rise[before]) < 1e-3)
    if load_case == "physical":
        steel_ball_weight_n = 7850.0 * 4.0 / 3.0 * np.pi * 0.025**3 * 9.81  # 50 mm steel ball
        assert np.allclose(cols["ball_plate_force_n"][before], steel_ball_weight_n, rtol=1e-6)
    else:
        assert np.all(cols["ball_plate_force_n"] == 0.0)
