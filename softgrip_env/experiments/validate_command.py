"""``softgrip validate``: the fitted fingers against FEM cases no fit used (JSON, CSV, plot, report).

Writes ``validation.json`` (every case, finger model, measure and threshold), ``validation.csv``
(the curves), ``validation.png``, the pull-out's ``pull_out.csv`` and ``pull_out.png`` (where its
FEM record is shipped) and ``report.md`` (:mod:`softgrip_env.experiments.validation`), with
``manifest.json``, as one output set. ``--in-sample`` adds the fitted static-ball sweeps;
``--finger-model`` (repeatable) picks the finger models (default: every one with a default fit).
Exit status 0 whether or not the thresholds hold: the report says which do.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from softgrip_env.experiments.manifest import write_manifest
from softgrip_env.experiments.validation import (
    plot_pull_out,
    plot_validation,
    pull_out_csv,
    report_markdown,
    run_validation,
    validation_csv,
)
from softgrip_env.io_utils import OutputFolder, atomic_write_json, atomic_write_text
from softgrip_env.mjcf.finger_models import registry

VALIDATION_FILES = (
    "validation.json",
    "validation.csv",
    "validation.png",
    "pull_out.csv",
    "pull_out.png",
    "report.md",
    "manifest.json",
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--in-sample", action="store_true", help="also compare on the sweeps the fits used")
    parser.add_argument("--out", type=Path, default=Path("outputs/validate"), help="output folder")
    parser.add_argument(
        "--finger-model",
        action="append",
        choices=registry.names(),
        default=None,
        help="finger model to validate (repeatable; default: every model with a default fitted file)",
    )


def run_from_args(args: argparse.Namespace) -> int:
    with OutputFolder(args.out, VALIDATION_FILES, command="softgrip validate") as stage:
        t0 = time.perf_counter()
        models = tuple(args.finger_model) if args.finger_model else None
        result = run_validation(in_sample=args.in_sample, finger_models=models)
        atomic_write_json(stage / "validation.json", result)
        atomic_write_text(stage / "validation.csv", validation_csv(result))
        if result["cases"]:
            plot_validation(result, stage / "validation.png")
        if result["pull_out"]:
            atomic_write_text(stage / "pull_out.csv", pull_out_csv(result))
            plot_pull_out(result, stage / "pull_out.png")
        report = report_markdown(result)
        atomic_write_text(stage / "report.md", report)
        files = [p.name for p in stage.iterdir()] + ["manifest.json"]
        config = {"in_sample": args.in_sample, "finger_models": sorted({r["finger_model"] for r in result["cases"]})}
        write_manifest(stage, "validation", config, time.perf_counter() - t0, files)
    print(report, end="")
    return 0
