"""python -m benchmark: the command line (help texts are plain text).

Commands::

    run SCENARIO [--budget full|smoke] [--executor local|ray] [--workers N] [--run-dir DIR]
        [--ray-cpus-per-cell C]
    list                       the scenarios, with their descriptions
    validate FILE...           check scenario files (and their designs and agent options)
                               and plant files (and their designs)
    design TARGET              the safety design (JSON) of a scenario or a plant
    tables RUN_DIR [--columns K,...] [--conditions C,...] [--reference LABEL] [--compare K,...]
                               rebuild tables, comparisons and plots from a run's stored data
    summary RUN_DIR... [--columns K,...] [--conditions [S:]C,...] [--agents A,...] [--out DIR]
        [--reference LABEL] [--compare K,...]
                               chosen rows of several runs (of one scenario or several) in
                               one table, with their comparisons
    video RUN_DIR              render an A1 episode of a run to a GIF (MUJOCO_GL=egl)
    certify RUN_DIR [--model linear|plant] [--budget-s S] [--budget-boxes N] [--disturbance D]
        [--agents A,...] [--seeds K,...]
                               prove one-step invariance of Ω for each trained agent, or
                               find a state that leaves it (certificates/<key>.json)
    report RUN_DIR --out PAGE  write a finished run's facts, tables and figures into a
                               docs results page (its marked block; the rest kept)

A bad input (scenario, plant file, FMU, agent, option) exits with code 2 and a message
naming the file, the field, what was found and what was expected; nothing is written.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from benchmark.errors import EXIT_USER_ERROR, DesignError, UserInputError

EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, what a shell reports for a writer cut off by `| head`


def _run(args: argparse.Namespace) -> int:
    from benchmark.run.runner import run_scenario
    from benchmark.run.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.budget)
    summary = run_scenario(
        scenario,
        executor=args.executor,
        workers=args.workers,
        run_dir=Path(args.run_dir) if args.run_dir else None,
        show_progress=not args.quiet,
        ray_cpus_per_cell=args.ray_cpus_per_cell,
    )
    root = summary.store.root
    print(f"run folder: {root}")
    print(
        f"cells: {len(summary.ran)} ran, {len(summary.skipped)} already done, "
        f"{len(summary.failed)} failed"
    )
    table = root / "table.md"
    if table.is_file():
        print(table.read_text())
    for key, error in summary.failed.items():
        print(f"FAILED {key}: {error.splitlines()[0]}", file=sys.stderr)
    return 1 if summary.failed else 0


def _list(args: argparse.Namespace) -> int:
    from benchmark.catalog import list_scenario_files
    from benchmark.config_file import read_yaml

    for path in list_scenario_files():
        data = read_yaml(path)
        print(f"{path.stem:<22} {data.get('description', '')}")
    return 0


def _is_plant_file(target: str) -> bool:
    """A YAML file whose ``plant`` is a section (a plant file), where a scenario's
    ``plant`` names one. A file that is no YAML mapping is not: it is then reported
    as a scenario file."""
    from benchmark.config_file import read_yaml

    path = Path(target)
    if not path.is_file():
        return False
    try:
        return isinstance(read_yaml(path).get("plant"), dict)
    except UserInputError:
        return False


def _validate_plant_file(path: Path) -> str:
    """Check a plant file as ``validate`` does (schema, simulator, safety design, its first
    reset); the line it prints."""
    from benchmark.plants.plant_file import load_plant_definition, open_plant
    from benchmark.run.checks import check_plant_starts
    from benchmark.run.scenario import check_simulator_file
    from benchmark.safety.plant_design import design_for

    definition = check_simulator_file(load_plant_definition(path))
    plant = open_plant(definition.spec)
    try:
        design_for(definition, plant)
    finally:
        plant.close()
    check_plant_starts(definition)
    spec = definition.spec
    return (
        f"{definition.source}: ok (plant file of {definition.name}; states "
        f"{', '.join(spec.state_names)}; actions {', '.join(spec.action_names)})"
    )


def _validate(args: argparse.Namespace) -> int:
    from benchmark.run.checks import preflight
    from benchmark.run.scenario import load_scenario

    for name in args.files:
        if _is_plant_file(name):
            print(_validate_plant_file(Path(name)))
            continue
        scenario = load_scenario(name)
        load_scenario(name, "smoke")
        preflight(scenario)
        agents = ", ".join(a.name for a in scenario.file.agents)
        conditions = ", ".join(t.name for t in scenario.file.test_conditions)
        print(f"{scenario.source}: ok ({scenario.plant.name}; agents {agents}; test {conditions})")
    return 0


def _is_scenario(target: str) -> bool:
    """A scenario name or file (it has ``agents``), as opposed to a plant file or name."""
    from benchmark.catalog import scenario_dirs
    from benchmark.config_file import read_yaml

    path = Path(target)
    if path.suffix in (".yaml", ".yml") or path.is_file():
        return "agents" in read_yaml(path)
    return any((d / f"{target}.yaml").is_file() for d in scenario_dirs())


def _design(args: argparse.Namespace) -> int:
    from benchmark.run.checks import check_plant_starts

    if _is_scenario(args.target):
        from benchmark.run.scenario import load_scenario, scenario_design

        scenario = load_scenario(args.target)
        design = scenario_design(scenario)
        check_plant_starts(scenario.plant)
    else:
        from benchmark.plants.plant_file import load_plant_definition, open_plant
        from benchmark.safety.plant_design import design_for

        definition = load_plant_definition(args.target)
        plant = open_plant(definition.spec)
        try:
            design = design_for(definition, plant)
        finally:
            plant.close()
        check_plant_starts(definition)
    print(json.dumps(design.to_json(), indent=2))
    return 0


def _tables(args: argparse.Namespace) -> int:
    from benchmark.report.tables import write_tables
    from benchmark.run_store import RunStore

    root = Path(args.run_dir)
    if not (root / "manifest.json").is_file():
        raise UserInputError(
            root, found="no manifest.json", expected="a run folder (results/<scenario>/<run-id>)"
        )
    table = write_tables(
        RunStore(root),
        columns=_names(args.columns),
        conditions=_names(args.conditions),
        reference=args.reference,
        compare=_names(args.compare),
    )
    if table is None:
        raise UserInputError(
            root, found="no finished cells", expected="a run with at least one finished cell"
        )
    print((root / "table.md").read_text())
    return 0


def _names(option: str | None) -> list[str] | None:
    """A comma-separated option as a list (None where not given)."""
    return None if option is None else [n.strip() for n in option.split(",") if n.strip()]


def _integers(option: str | None, name: str) -> list[int] | None:
    """A comma-separated option of integers as a list (None where not given)."""
    names = _names(option)
    if names is not None and not all(n.lstrip("-").isdigit() for n in names):
        raise UserInputError(name, found=option, expected="comma-separated integers, e.g. 0,1")
    return None if names is None else [int(n) for n in names]


def _summary(args: argparse.Namespace) -> int:
    from benchmark.report.tables import write_summary

    _, md, _ = write_summary(
        [Path(r) for r in args.runs],
        Path(args.out) if args.out else None,
        columns=_names(args.columns),
        conditions=_names(args.conditions),
        agents=_names(args.agents),
        reference=args.reference,
        compare=_names(args.compare),
    )
    print(md)
    if args.out:
        print(f"written: {Path(args.out) / 'summary'}.{{csv,md,tex}}, summary_comparisons.csv")
    return 0


def _video(args: argparse.Namespace) -> int:
    from benchmark.run.video import render_run

    out = Path(args.out) if args.out else None
    print(render_run(Path(args.run_dir), out, cell=args.cell, condition=args.condition))
    return 0


def _certify(args: argparse.Namespace) -> int:
    from benchmark.report.tables import write_tables
    from benchmark.run.certification import Budget, certify_run
    from benchmark.run_store import RunStore

    root = Path(args.run_dir)
    certify_run(
        root,
        args.model,
        Budget(args.budget_s, args.budget_boxes),
        args.disturbance,
        progress=True,
        agents=_names(args.agents),
        seeds=_integers(args.seeds, "--seeds"),
    )
    write_tables(RunStore(root))
    return 0


def _report(args: argparse.Namespace) -> int:
    from benchmark.report.results_page import write_results_page

    print(f"written: {write_results_page(Path(args.run_dir), Path(args.out))}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every command."""
    parser = argparse.ArgumentParser(
        prog="python -m benchmark",
        description="phydrl-bench: train and test agents on a scenario's plant, and report.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run (or resume) a scenario")
    run.add_argument("scenario", help="scenario name (see the list command) or a YAML file")
    run.add_argument("--budget", default="full", choices=["full", "smoke"])
    run.add_argument("--executor", default="local", choices=["local", "ray"])
    run.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local worker processes (default: cores; 1 runs the cells in this process), or "
        "with --executor ray the CPUs of the local Ray instance it starts",
    )
    run.add_argument(
        "--run-dir",
        default=None,
        help="the run folder (default: <results>/<scenario>/<budget>-<hash>, where <results> "
        "is $PHYDRL_BENCH_RESULTS or ./results of the current directory)",
    )
    run.add_argument(
        "--ray-cpus-per-cell",
        type=float,
        default=None,
        help="with --executor ray, the CPUs each cell reserves (default 1; an agent's "
        "resources: {CPU: n} in the scenario overrides it)",
    )
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_run)
    sub.add_parser("list", help="list the scenarios").set_defaults(func=_list)
    val = sub.add_parser(
        "validate", help="check scenario files (or plant files) without running them"
    )
    val.add_argument("files", nargs="+")
    val.set_defaults(func=_validate)
    des = sub.add_parser("design", help="print the safety design of a scenario or plant as JSON")
    des.add_argument("target", help="scenario or plant name, or a path")
    des.set_defaults(func=_design)
    tab = sub.add_parser("tables", help="rebuild tables and plots of a run from its stored data")
    tab.add_argument("run_dir")
    columns_help = (
        "metric columns of table.md and table.tex, comma-separated names of table.csv "
        "without _mean (e.g. violation_rate_omega,envelope_invariance,train_violation_steps)"
    )
    tab.add_argument("--columns", default=None, help=columns_help + "; default: compact")
    tab.add_argument(
        "--conditions", default=None, help="test conditions shown, comma-separated, in order"
    )
    reference_help = (
        "the agent label every other agent is compared against (default: the scenario's "
        "report.reference, else its lmi row)"
    )
    compare_help = (
        "metrics compared beside the headline ones, comma-separated names of table.csv "
        "without _mean (e.g. return_omega,theorem53_share_omega)"
    )
    tab.add_argument("--reference", default=None, help=reference_help)
    tab.add_argument("--compare", default=None, help=compare_help)
    tab.set_defaults(func=_tables)
    summ = sub.add_parser("summary", help="chosen rows of several runs in one table")
    summ.add_argument("runs", nargs="+", help="run folders (results/<scenario>/<run-id>)")
    summ.add_argument("--columns", default=None, help=columns_help + "; default: compact")
    summ.add_argument(
        "--conditions",
        default=None,
        help="rows shown, comma-separated, in order: condition or scenario:condition",
    )
    summ.add_argument("--agents", default=None, help="agents shown, comma-separated, in order")
    summ.add_argument(
        "--out", default=None, help="folder for summary.{csv,md,tex} (default: print only)"
    )
    summ.add_argument("--reference", default=None, help=reference_help + ", in every run")
    summ.add_argument("--compare", default=None, help=compare_help)
    summ.set_defaults(func=_summary)
    vid = sub.add_parser("video", help="render an A1 episode of a run to a GIF (MUJOCO_GL=egl)")
    vid.add_argument("run_dir")
    vid.add_argument("--out", default=None, help="GIF path (default: <run>/videos/...)")
    vid.add_argument("--cell", default=None, help="cell key, e.g. lmi__seed0 (default: the first)")
    vid.add_argument("--condition", default=None, help="test condition (default: the first)")
    vid.set_defaults(func=_video)
    cert = sub.add_parser(
        "certify", help="prove one-step invariance of Ω for each trained agent of a run"
    )
    cert.add_argument("run_dir")
    cert.add_argument(
        "--model",
        default="linear",
        choices=["linear", "plant"],
        help="the design's linear model, or the plant's nonlinear step (the cart-pole's)",
    )
    cert.add_argument("--budget-s", type=float, default=300.0, help="seconds per cell")
    cert.add_argument(
        "--budget-boxes",
        type=int,
        default=None,
        help="boxes bounded per cell, at most (with a --budget-s that never runs out, the "
        "certificate is the same on any machine and load)",
    )
    cert.add_argument(
        "--disturbance",
        type=float,
        default=None,
        help="bound on each disturbance input (default: the scenario's declared bound)",
    )
    cert.add_argument(
        "--agents",
        default=None,
        help="certify only these agents' cells, comma-separated labels (e.g. lmi_Fs,drl)",
    )
    cert.add_argument(
        "--seeds", default=None, help="certify only these seeds' cells, comma-separated (e.g. 0,1)"
    )
    cert.set_defaults(func=_certify)
    rep = sub.add_parser(
        "report", help="write a finished run's facts, tables and figures into a docs page"
    )
    rep.add_argument("run_dir")
    rep.add_argument(
        "--out",
        required=True,
        help="the page, e.g. docs/results/NAME.md: its block of the run's scenario is "
        "rewritten (the rest kept), or the page created",
    )
    rep.set_defaults(func=_report)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit code (2 for a bad input, 141 when the reader
    of the output went away, as after ``| head``)."""
    try:
        code = _main(argv)
        sys.stdout.flush()
    except BrokenPipeError:
        # the reader of stdout is gone: stop quietly, and let the interpreter's final
        # flush of what is left go nowhere
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    return code


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "workers", None) is not None and args.workers < 1:
        parser.exit(
            EXIT_USER_ERROR,
            f"error: --workers: found {args.workers}, expected a positive integer\n",
        )
    try:
        return args.func(args)
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except DesignError as exc:
        print(f"error: safety design failed: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
