"""Design studies (softgrip_env.designs): the design file and its hash, and one tiny study run
sequentially, on a local Ray instance, on a simulated two-node Ray cluster and through a killed
worker, giving the same table every time, and a rerun that computes nothing.

The tiny study: two designs (wall 1.0 and 1.5 mm) of a short 4-rib finger in a softer silicone
(C10 = 300 kPa), coarse mesh with trilinear hex8 elements and the paper's load case (hex8 locks in
the thin walls, so the FEM numbers are not the reference's; the claims here are about the
engines and the cache, which do not depend on the element, and hex8 makes a free sweep of three
pressures take about 3 s instead of 30 s), free sweeps only, the chain model, two spacings, the
50 mm sphere, two evaluation pressures. The sequential run fills the cache once for the module;
each Ray run starts from a fresh cache holding only what its claim does not check.
Cost on the 2-core development machine: the whole file (24 tests) 63 s with other work keeping the
load average near 3.4 (in another run at that load: the optimiser test, two coarse and two
default-mesh hex8 sweeps, 15 s; the killed-worker study 9 s; the two-node cluster 10 s; the
sequential study 8 s); with the two cores loaded 4x over it took 260 s.
"""

from __future__ import annotations

import csv
import functools
import io
import json
import os
import shutil
import signal
import sys
from dataclasses import replace
from pathlib import Path

import pytest
import ray
from ray.cluster_utils import Cluster

from softgrip_env.designs.cache import DiskCache, task_key
from softgrip_env.designs.design import DesignError, design_from_dict, load_design
from softgrip_env.designs.engines import RayEngine, SequentialEngine, Task
from softgrip_env.designs.evaluate import EvaluationConfig
from softgrip_env.designs.study import StudyConfig, execute_task, run_study, sweep_tasks, write_outputs


def _design_dict(name: str, wall_mm: float) -> dict:
    return {
        "name": name,
        "finger": {"length_mm": 35.0, "n_ribs": 4, "wall_thickness_mm": wall_mm},
        "material": {"c10_kpa": 300.0},
        "gripper": {"spacings_mm": [28.0, 32.0], "ball_center_depth_mm": 35.0},
        "fem": {"mesh": "coarse", "element": "hex8", "load_case": "paper"},
    }


CONFIG = StudyConfig(
    designs=(design_from_dict(_design_dict("wall-1.0", 1.0)), design_from_dict(_design_dict("wall-1.5", 1.5))),
    fem_pressures_pa=(10e3, 20e3, 30e3),
    evaluation=EvaluationConfig(pressures_pa=(20e3, 40e3)),
)
N_SWEEPS = 2  # one free sweep per design
N_EVALS = 4  # 2 designs x 2 spacings x 1 object


# ---------------------------------------------------------------------- the design file
_TOML = """
name = "explicit"
[finger]
width_mm = 20
height_mm = 25.0
length_mm = 62
wall_thickness_mm = 1
base_thickness_mm = 5
n_ribs = 8
rib_pitch_mm = 7
rib_gap_mm = 2
[material]
name = "KE-575-U"
[gripper]
n_fingers = 3
spacings_mm = [30, 35]
[fem]
load_case = "physical"
mesh = "default"
"""


def test_design_hash_ignores_key_order_file_format_omitted_defaults_and_name(tmp_path):
    """The content hash is of the canonical SI form: a TOML file stating every default with a rib
    pitch, and a JSON file in another key order that states only the spacings and the rib chamber
    length the pitch implies (7 - 2 gap - 2 x 1 wall = 3 mm), under another name, are one design;
    a wall 0.1 mm thicker is another."""
    toml_path = tmp_path / "a.toml"
    toml_path.write_text(_TOML)
    json_path = tmp_path / "b.json"
    json_path.write_text(json.dumps({"gripper": {"spacings_mm": [30.0, 35.0]}, "finger": {"rib_chamber_length_mm": 3}}))
    a, b = load_design(toml_path), load_design(json_path)
    assert (a.name, b.name) == ("explicit", "b")
    assert a.content_hash == b.content_hash
    thicker = design_from_dict({**json.loads(json_path.read_text()), "finger": {"wall_thickness_mm": 1.1}})
    assert thicker.content_hash != a.content_hash
    # the file form a design writes reads back as the same design
    assert design_from_dict(thicker.to_file_dict()).content_hash == thicker.content_hash


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"finger": {"length_mm": 620000}}, ["[finger] length_mm=620000", "[5, 500] mm"]),
        ({"finger": {"wall_thickness_mm": 0.0}}, ["[finger] wall_thickness_mm=0.0", "(0, 100] mm"]),
        ({"finger": {"n_ribs": 2.5}}, ["[finger] n_ribs=2.5", "integers 1..100"]),
        ({"finger": {"n_ribs": 30}}, ["ribs do not fit", "n_ribs integers 1..8"]),
        ({"finger": {"rib_pitch_mm": 3, "rib_gap_mm": 2}}, ["[finger] rib_pitch_mm=3", "(4, 100] mm"]),
        ({"material": {"c10_kpa": 1e9}}, ["[material] c10_kpa=1000000000.0", "[0.1, 100000] kPa"]),
        ({"material": {"name": "rubber"}}, ["[material] name='rubber'", "KE-575-U"]),
        ({"gripper": {"spacings_mm": [35, 30]}}, ["spacings_mm=[35, 30]", "ascending"]),
        ({"gripper": {"spacings_mm": [5]}}, ["spacings_mm[0]=5", "overlap", "(0.0057735, 0.5] m"]),
        ({"gripper": {"spacings_mm": [30], "n_fingers": 12}}, ["[gripper] n_fingers=12", "integers 2..8"]),
        ({"fem": {"mesh": "huge"}}, ["[fem] mesh='huge'", "'coarse', 'default', 'fine'"]),
        ({"finger": {"lenght_mm": 60}}, ["[finger] lenght_mm=60 is unknown", "length_mm"]),
        ({"fingers": {}}, ["fingers={} is unknown", "finger"]),
    ],
)
def test_design_file_refuses_bad_values_naming_parameter_value_and_range(change, words):
    """A bad value is refused with the file, its [section] parameter, the value as written and the
    valid range in the file's unit (or the other fields it conflicts with)."""
    data = {"gripper": {"spacings_mm": [30.0]}}
    data.update(change)
    with pytest.raises(DesignError) as info:
        design_from_dict(data, source="d.toml")
    message = str(info.value)
    assert message.startswith("d.toml: ")
    for word in words:
        assert word in message, message


def test_study_refuses_a_design_the_fem_cannot_sweep():
    """The physical load case's rib self-contact exists for hex27 elements only: a study with a
    physical hex8 design is refused before any task runs, naming the design and the element."""
    d = design_from_dict({**_design_dict("bad", 1.0), "fem": {"mesh": "coarse", "element": "hex8"}})
    with pytest.raises(ValueError, match="design 'bad'.*hex8"):
        StudyConfig(designs=(d,))


# ---------------------------------------------------------------------- the study
@pytest.fixture(scope="module")
def sequential(tmp_path_factory):
    """The tiny study run once in this process, filling a cache (shared by the tests below)."""
    cache_dir = tmp_path_factory.mktemp("design_cache_seq")
    result = run_study(CONFIG, SequentialEngine(progress=False), DiskCache(cache_dir))
    return result, cache_dir


def _seeded_cache(src: Path, dst: Path, stages: tuple[str, ...]) -> DiskCache:
    for stage in stages:
        shutil.copytree(src / stage, dst / stage)
    return DiskCache(dst)


def test_sequential_study_has_a_row_per_case_and_no_grip_below_contact_onset(sequential):
    """Every design x spacing x pressure has its row; the fingers lift something in some cases and
    nothing in others (so the identity tests below compare real numbers), and no case lifts an
    object at a pressure below its contact onset: what the fingers do not touch they cannot hold."""
    result, _ = sequential
    assert len(result.rows) == 2 * 2 * 2
    assert {(r["design"], r["spacing_mm"], r["pressure_kpa"]) for r in result.rows} == {
        (d, s, p) for d in ("wall-1.0", "wall-1.5") for s in (28.0, 32.0) for p in (20.0, 40.0)
    }
    capacities = [r["capacity_kg"] for r in result.rows]
    assert any(c > 0 for c in capacities) and any(c == 0 for c in capacities), capacities
    for r in result.rows:
        onset = r["contact_onset_kpa"]
        if onset is None or r["pressure_kpa"] < onset:
            assert r["capacity_kg"] == 0.0, r
    assert result.stages["sweep"]["tasks"] == result.stages["sweep"]["computed"] == N_SWEEPS


def test_rerun_recomputes_nothing(sequential):
    """A second run over the same cache reads every task back (hits = tasks, nothing computed or
    written) and gives the same table."""
    result, cache_dir = sequential
    cache = DiskCache(cache_dir)
    again = run_study(CONFIG, SequentialEngine(progress=False), cache)
    for stage, n in (("sweep", N_SWEEPS), ("fit", 2), ("evaluate", N_EVALS)):
        assert again.stages[stage]["cache_hits"] == n, again.stages
        assert again.stages[stage]["computed"] == 0, again.stages
    assert sum(cache.writes.values()) == 0
    assert again.rows == result.rows


def test_written_table_reads_back_as_the_rows_and_the_plots_are_written(sequential, tmp_path):
    """design_study.csv holds every row with its numbers exactly (shortest round-trip reals: the
    CSV read back is the table), beside the two plots and the manifest with the stage costs."""
    from softgrip_env.designs.table import COLUMNS

    result, _ = sequential
    paths = write_outputs(result, CONFIG, tmp_path)
    assert sorted(p.name for p in paths) == sorted(
        ["design_study.csv", "capacity_vs_pressure.png", "pareto_capacity_stress.png", "manifest.json"]
    )
    with (tmp_path / "design_study.csv").open() as fh:
        back = list(csv.DictReader(fh))
    assert len(back) == len(result.rows)
    for row, read in zip(result.rows, back, strict=True):
        for c in COLUMNS:
            v = row[c]
            if v is None:
                assert read[c] == "", (c, read[c])
            elif isinstance(v, float):
                assert float(read[c]) == v, c
            else:
                assert read[c] == str(v), c
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["stages"] == result.stages


def test_free_ball_sweeps_report_the_lifting_case_consistently_with_the_free_finger(tmp_path):
    """With ``free_ball_sweeps`` every spacing also gets the FEM's lifting case (the ball unbonded on
    the plate, paper load case: no gravity), one row per FEM pressure, written as its own table and
    cached like every sweep. Where no finger touches the ball, the ball stays where it rests (no rise,
    no plate force, not lifted) and the finger's peak stress is the free finger's at that pressure:
    the ball plays no part (0.1 %: both are solved to the Newton tolerance, 1e-6 of the load). Where
    the ball is lifted, a finger presses on it and it has moved straight up (the grip's symmetry).
    The bonded sweeps keep their keys: the fit reads the same free sweep as without
    the free ball."""
    design = design_from_dict(_design_dict("wall-1.0", 1.0))
    config = StudyConfig(
        designs=(design,),
        fem_pressures_pa=(20e3, 40e3, 60e3),  # contact at RS 28 mm comes between 20 and 40 kPa here
        evaluation=EvaluationConfig(pressures_pa=(40e3,)),
        free_ball_sweeps=True,
    )
    cache = DiskCache(tmp_path / "cache")
    result = run_study(config, SequentialEngine(progress=False), cache)
    rows = result.free_ball_rows
    assert [(r["spacing_mm"], r["pressure_kpa"]) for r in rows] == [(s, p) for s in (28.0, 32.0) for p in (20, 40, 60)]
    assert result.stages["sweep"]["computed"] == 3  # the free sweep and one free-ball sweep per spacing
    free_csv = cache.get("sweep", _free_key(config))["csv"]
    free = {float(r["pressure_kpa"]): r for r in csv.DictReader(io.StringIO(free_csv))}
    touching = [r for r in rows if r["in_contact"]]
    apart = [r for r in rows if not r["in_contact"]]
    assert touching and apart, rows  # both kinds of row are checked
    for r in apart:
        assert r["ball_rise_mm"] == 0.0 and r["ball_plate_force_n"] == 0.0 and r["contact_force_n"] == 0.0
        assert r["finger_vm_max_kpa"] == pytest.approx(float(free[r["pressure_kpa"]]["finger_vm_max_kpa"]), rel=1e-3)
    lifted = [r for r in rows if r["lifted"]]
    assert lifted, rows  # the check below sees a lift
    for r in lifted:
        # in the paper's case (no gravity) only a finger can move the ball, and the three fingers' grip
        # is symmetric about the axis, so the ball moves straight up: its average displacement is its
        # rise (1e-6 mm: the sweep CSV's seven significant digits of a 0.01-0.1 mm rise)
        assert r["in_contact"] == 1 and r["contact_force_n"] > 0.0, r
        assert r["ball_avg_displacement_mm"] == pytest.approx(r["ball_rise_mm"], abs=1e-6), r
    written = write_outputs(result, config, tmp_path / "out", plots=False)
    table = tmp_path / "out" / "design_free_ball.csv"
    assert table in written
    read = list(csv.DictReader(table.open()))
    assert [float(r["ball_rise_mm"]) for r in read] == [r["ball_rise_mm"] for r in rows]


def _free_key(config: StudyConfig) -> str:
    """The cache key of the (only) design's free sweep, as the study without free-ball sweeps makes it."""
    return sweep_tasks(replace(config, free_ball_sweeps=False))[config.designs[0].content_hash][0].key


def test_pareto_front_keeps_exactly_the_points_no_other_beats():
    """A point is on the front when no other has at least its capacity at no more stress and is
    better in one; ties stay (neither beats the other)."""
    from softgrip_env.designs.table import pareto_front

    points = [(1.0, 100.0), (2.0, 200.0), (1.5, 250.0), (0.5, 50.0), (2.0, 200.0), (0.4, 60.0)]
    # (1.5, 250) is beaten by (2, 200); (0.4, 60) by (0.5, 50); the two (2, 200) tie
    assert pareto_front(points) == [3, 0, 1, 4]


def test_a_changed_stage_input_gets_a_new_task_key():
    """The cache key covers the stage's inputs: other pressures, another spacing or another design
    is another task; the same inputs are the same task."""
    d = CONFIG.designs[0]
    base = task_key("sweep", d.content_hash, {"spacing_m": None, "pressures_pa": [10e3, 20e3]})
    assert base == task_key("sweep", d.content_hash, {"pressures_pa": [10e3, 20e3], "spacing_m": None})
    assert base != task_key("sweep", d.content_hash, {"spacing_m": None, "pressures_pa": [10e3, 25e3]})
    assert base != task_key("sweep", d.content_hash, {"spacing_m": 0.03, "pressures_pa": [10e3, 20e3]})
    assert base != task_key("sweep", CONFIG.designs[1].content_hash, {"spacing_m": None, "pressures_pa": [10e3, 20e3]})


KILLED_LABEL = "wall-1.0 free"


def _kill_worker_on_first_try(marker_dir: str, task: Task) -> dict:
    """The study's task function, except that the first try of one FEM sweep kills its own worker
    process (SIGKILL, as the OOM killer or a lost node would); each try is logged in a marker file."""
    if task.stage == "sweep" and task.label == KILLED_LABEL:
        log = Path(marker_dir) / "tries"
        with log.open("a") as fh:
            fh.write(f"{os.getpid()}\n")
        if len(log.read_text().split()) == 1:
            os.kill(os.getpid(), signal.SIGKILL)
    return execute_task(task)


def _log_node(marker_dir: str, task: Task) -> dict:
    """The study's task function, recording which Ray node ran each task."""
    node = ray.get_runtime_context().get_node_id()
    (Path(marker_dir) / f"{task.key}.node").write_text(node)
    return execute_task(task)


@pytest.fixture(scope="class")
def local_ray():
    """A local Ray instance on two cores for the tests of the class."""
    # the wrapped task functions above live in this test module, which Ray's workers cannot import
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


@pytest.mark.usefixtures("local_ray")
class TestLocalRay:
    def test_local_ray_gives_the_sequential_table(self, sequential, tmp_path):
        """On a local Ray instance, fits and evaluations (a fresh cache; the FEM sweeps read back)
        give the sequential table bit for bit."""
        seq, seq_cache = sequential
        cache = _seeded_cache(seq_cache, tmp_path / "cache", ("sweep",))
        engine = RayEngine(progress=False)
        result = run_study(CONFIG, engine, cache)
        assert result.engine["engine"] == "ray"
        assert result.stages["sweep"]["cache_hits"] == N_SWEEPS
        assert result.stages["fit"]["computed"] == 2 and result.stages["evaluate"]["computed"] == N_EVALS
        assert result.rows == seq.rows

    def test_killed_worker_task_is_retried_and_the_study_completes(self, sequential, tmp_path):
        """From an empty cache on Ray, the first try of one FEM sweep kills its worker; Ray runs the
        task again (max_retries), the study completes with every stage computed, and the table is
        the sequential one (the FEM sweeps now solved in the Ray workers too). A rerun over that
        cache recomputes nothing: what the interrupted study finished was cached whole."""
        seq, _ = sequential
        markers = tmp_path / "markers"
        markers.mkdir()
        engine = RayEngine(progress=False)
        task_fn = functools.partial(_kill_worker_on_first_try, str(markers))
        result = run_study(CONFIG, engine, DiskCache(tmp_path / "cache"), task_fn=task_fn)
        tries = (markers / "tries").read_text().split()
        assert len(tries) == 2 and tries[0] != tries[1], tries  # killed once, then run by a new worker
        assert result.stages["sweep"]["computed"] == N_SWEEPS
        assert result.rows == seq.rows
        cache = DiskCache(tmp_path / "cache")
        again = run_study(CONFIG, SequentialEngine(progress=False), cache)
        for stage in ("sweep", "fit", "evaluate"):
            assert again.stages[stage]["computed"] == 0, again.stages
        assert sum(cache.writes.values()) == 0
        assert again.rows == seq.rows


def test_two_node_cluster_gives_the_sequential_table(sequential, tmp_path):
    """On a simulated two-node cluster (ray.cluster_utils.Cluster, one core per node), joined by
    address, the fits and evaluations run on both nodes and give the sequential table bit for bit."""
    seq, seq_cache = sequential
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    try:
        cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        engine = RayEngine(address=cluster.address, progress=False)
        try:
            markers = tmp_path / "nodes"
            markers.mkdir()
            cache = _seeded_cache(seq_cache, tmp_path / "cache", ("sweep",))
            result = run_study(CONFIG, engine, cache, task_fn=functools.partial(_log_node, str(markers)))
            assert result.engine["nodes"] == 2
            nodes = {p.read_text() for p in markers.glob("*.node")}
            assert len(nodes) == 2, nodes
            assert result.rows == seq.rows
        finally:
            engine.close()
            ray.shutdown()
    finally:
        cluster.shutdown()


# ---------------------------------------------------------------------- the optimiser
def test_optimizer_reports_the_feasible_trial_with_most_capacity_confirmed_on_the_default_mesh(sequential, tmp_path):
    """Optuna's search (2 trials: the base design, then one sampled wall thickness) reports as best
    the feasible trial with the largest capacity; the confirmation evaluates that design and the
    base on the search mesh (the trial's numbers, read back from the cache) and on the default mesh
    (the same fingers, new designs: new FEM sweeps). A stress limit below every trial's stress
    leaves no feasible trial and nothing to confirm, and that second search, over the same cache,
    solves no FEM sweep. The base's free sweep comes from the sequential study's cache: it differs
    from that study's design only in its spacings, which a free sweep does not depend on."""
    from softgrip_env.designs.optimize import OptimizeConfig, SearchParam, optimize

    _, seq_cache = sequential
    cache = _seeded_cache(seq_cache, tmp_path / "cache", ("sweep",))
    cfg = OptimizeConfig(
        base=CONFIG.designs[0],
        params=(SearchParam("wall_thickness_mm", 0.8, 1.6),),
        spacing_m=0.028,
        pressure_pa=40e3,
        max_stress_pa=1e9,  # every trial feasible
        n_trials=2,
        batch=2,
        ball_sweeps=False,
        fem_pressures_pa=CONFIG.fem_pressures_pa,
    )
    engine = SequentialEngine(progress=False)
    result = optimize(cfg, engine, cache)
    done = [t for t in result.trials if t["state"] == "complete"]
    assert done[0]["values"] == {"wall_thickness_mm": 1.0}  # the base design is trial 0
    assert cache.hits["sweep"] >= 1  # ... whose free sweep was read back
    assert result.best == max(done, key=lambda t: t["capacity_kg"])
    search, confirm = result.confirmation["coarse"], result.confirmation["default"]
    for key in ("capacity_kg", "finger_vm_max_pa"):
        assert search["best"][key] == result.best[key]
    assert search["best"]["design_hash"] == result.best["design_hash"]
    assert confirm["best"]["design_hash"] not in (search["best"]["design_hash"], search["base"]["design_hash"])
    assert confirm["best"]["finger_vm_max_pa"] != search["best"]["finger_vm_max_pa"]  # a new FEM solve

    writes_before = cache.writes["sweep"]
    lowest = min(t["finger_vm_max_pa"] for t in done)
    strict = OptimizeConfig(**{**cfg.__dict__, "max_stress_pa": 0.5 * lowest})
    none = optimize(strict, engine, cache)
    assert none.best is None and none.confirmation == {}
    assert not any(t["feasible"] for t in none.trials if t["state"] == "complete")
    assert cache.writes["sweep"] == writes_before
