"""Mutation testing (`make mutate`) of the modules that produce published numbers.

For each module below, in a scratch copy of the last commit (``--working-tree``: of the
working tree as it is), so that the checkout gets no ``mutants/`` folder and no
half-mutated file, run mutmut over that module's functions
with only the fast test files that concern it, then print the score and every surviving
mutant with its diff. Not part of CI: it takes tens of minutes on two cores.

Usage::

    .venv/bin/python tests/mutation/mutate.py [MODULE ...]     # default: all modules
    make mutate [MODULES="metrics tables"] [MUTATE_DIR=/tmp/phydrl-mutate]

A module's name is a key of MODULES. The score is ``killed / (killed + survived + no
tests + timeout + suspicious)``; the known equivalent mutants are listed beside this file
(``equivalents.md``), and a run prints which survivors are not on that list.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EQUIVALENTS = Path(__file__).resolve().parent / "equivalents.md"
"""The equivalent mutants, each with its reason (also shown in docs/development.md)."""

FAST_TESTS = {
    "metrics": [
        "tests/test_metrics.py",
        "tests/test_metrics_oracle.py",
        "tests/test_table_oracle.py",
        "tests/test_properties.py",
        "tests/test_task.py",
        "tests/test_nonfinite_actions.py",
    ],
    "evaluation": ["tests/test_evaluation_oracle.py"],
    "env": [
        "tests/test_env.py",
        "tests/test_env_oracle.py",
        "tests/test_variations_oracle.py",
        "tests/test_evaluation_oracle.py",
        "tests/test_task.py",
    ],
    "rewards": [
        "tests/test_rewards.py",
        "tests/test_design_oracle.py",
        "tests/test_table_oracle.py",
        "tests/test_learner_oracle.py",
    ],
    "ddpg": ["tests/test_learner_oracle.py", "tests/test_ddpg.py"],
    # the certifier's bound code: the containment properties, not the slow B&B runs
    "relaxations": [
        "tests/test_bounds.py",
        "tests/test_certify.py::test_each_relaxation_contains_its_function",
        "tests/test_certify.py::test_network_and_product_bounds_contain_the_outputs",
    ],
    "taylor": [
        "tests/test_taylor.py",
        "tests/test_certify_plant.py::test_each_taylor_operation_contains_its_function",
        "tests/test_certify_plant.py::test_the_taylor_model_contains_the_real_step_on_random_boxes",
    ],
    # the B&B on the plant's step: its certified boxes sampled, its counterexamples re-stepped
    "plant_certificates": [
        "tests/test_certify_plant.py::test_lmi_is_certified_on_a_small_omega_of_the_nonlinear_plant",
        "tests/test_certify_plant.py::test_certified_boxes_of_a_random_phyn_policy_stay_in_omega",
        "tests/test_certify_plant.py::test_a_bump_that_pushes_out_of_omega_is_falsified_and_re_stepped",
    ],
}

# name: (file, mutant-name patterns (None: every function of the file), test files)
MODULES: dict[str, tuple[str, list[str] | None, list[str]]] = {
    "metrics": ("benchmark/report/metrics.py", None, FAST_TESTS["metrics"]),
    "aggregation": (
        "benchmark/report/aggregation.py",
        None,
        ["tests/test_table_oracle.py", "tests/test_properties.py"],
    ),
    "tables": (
        "benchmark/report/tables.py",
        None,
        ["tests/test_table_oracle.py", "tests/test_properties.py"],
    ),
    "comparisons": ("benchmark/report/comparisons.py", None, ["tests/test_comparisons.py"]),
    "comparison_tables": (
        "benchmark/report/comparison_tables.py",
        None,
        ["tests/test_comparisons.py"],
    ),
    "evaluation": ("benchmark/run/evaluation.py", None, FAST_TESTS["evaluation"]),
    "omega_starts": ("benchmark/run/omega_starts.py", None, FAST_TESTS["evaluation"]),
    "rewards": ("benchmark/safety/rewards.py", None, FAST_TESTS["rewards"]),
    "task": ("benchmark/plants/task.py", None, FAST_TESTS["env"] + ["tests/test_table_oracle.py"]),
    "env": ("benchmark/env/batched_env.py", None, FAST_TESTS["env"]),
    "episode_slot": ("benchmark/env/episode_slot.py", None, FAST_TESTS["env"]),
    "variations": (
        "benchmark/env/variations.py",
        None,
        [
            "tests/test_variations_oracle.py",
            "tests/test_properties.py",
            "tests/test_env.py",
            "tests/test_env_oracle.py",
        ],
    ),
    "variation_config": (
        "benchmark/env/variation_config.py",
        None,
        [
            "tests/test_variations_oracle.py",
            "tests/test_properties.py",
            "tests/test_env.py",
            "tests/test_env_oracle.py",
        ],
    ),
    # the batched episode metrics, held to episode_metrics bit for bit
    "metrics_batch": (
        "benchmark/report/metrics.py",
        ["benchmark.report.metrics.x_episode_metrics_batch__mutmut_*"],
        ["tests/test_batched_metrics.py", "tests/test_batched_evaluation.py"],
    ),
    # the agents' step records carried into the rows, and the Beta tables kept
    "step_records": (
        "benchmark/run/evaluation.py",
        ["benchmark.run.evaluation.xǁStepRecordsǁ*"],
        ["tests/test_agent_figures.py"],
    ),
    "beta_cache": (
        "benchmark/env/beta_table_cache.py",
        ["benchmark.env.beta_table_cache.xǁBetaTableCacheǁ*"],
        ["tests/test_beta_table_cache.py"],
    ),
    # the batch's disturbance tables, holding the rows read and growing
    "table_batch": (
        "benchmark/env/batched_variations.py",
        ["benchmark.env.batched_variations.xǁDisturbanceTableBatchǁ*"],
        ["tests/test_batched_env.py", "tests/test_beta_table_cache.py"],
    ),
    # Gymnasium's seeding at a reset, from the cache for a seed seen before
    "seeding": (
        "benchmark/env/episode_slot.py",
        [
            "benchmark.env.episode_slot.xǁEpisodeSlotǁ_seed__mutmut_*",
            "benchmark.env.episode_slot.x_seeded_state__mutmut_*",
        ],
        ["tests/test_env.py"],
    ),
    # the wrappers' own training counts
    "training_counts": (
        "agents/simplex.py",
        [
            "agents.simplex.xǁSimplexAgentǁact__mutmut_*",
            "agents.simplex.xǁSimplexAgentǁtraining_counts__mutmut_*",
        ],
        ["tests/test_agent_figures.py", "tests/test_simplex.py"],
    ),
    # the runtime-assurance figures (simplex switches, CBF interventions)
    "assurance": (
        "agents/assurance_metrics.py",
        None,
        ["tests/test_simplex.py", "tests/test_cbf_filter.py", "tests/test_agent_figures.py"],
    ),
    # the DDPG target and what feeds it: the buffer's not_done, the smoothing noise
    "ddpg_target": (
        "agents/ddpg.py",
        [
            "agents.ddpg.xǁDDPGǁtargets__mutmut_*",
            "agents.ddpg.xǁDDPGǁ_smoothing_noise__mutmut_*",
            "agents.ddpg.xǁReplayBufferǁadd__mutmut_*",
            "agents.ddpg.xǁReplayBufferǁadd_one__mutmut_*",
        ],
        FAST_TESTS["ddpg"],
    ),
    # the certifier's bound code (benchmark certify, issue #30)
    "taylor": ("benchmark/taylor.py", None, FAST_TESTS["taylor"]),
    "bounds": ("benchmark/safety/bounds.py", None, FAST_TESTS["relaxations"]),
    "cartpole_step": (
        "benchmark/plants/cartpole/step_bounds.py",
        None,
        [
            "tests/test_certify_plant.py::test_the_models_float_step_is_the_fmus",
            "tests/test_certify_plant.py::test_the_enclosure_adds_the_fmus_rounding_margin",
            "tests/test_certify_plant.py::"
            "test_the_step_factory_reads_integrator_and_solver_step_and_refuses_other_plants",
        ]
        + FAST_TESTS["taylor"][2:],
    ),
    "plant_model": ("benchmark/safety/plant_model.py", None, FAST_TESTS["plant_certificates"]),
    # the branch and bound itself: its tests run it (about a minute for the file)
    "certify": ("benchmark/safety/certify.py", None, ["tests/test_certify.py"]),
    # the certifier's box-level bounds of Ω's level and volume, by their sampling and
    # exact-volume tests (seconds a mutant, where "certify" takes a minute)
    "certify_bounds": (
        "benchmark/safety/certify.py",
        [
            f"benchmark.safety.certify.x_{name}__mutmut_*"
            for name in (
                "level_bound",
                "with_remainder",
                "level_lower",
                "level_upper",
                "levels",
                "omega_volume",
                "omega_volume_exact",
                "volume_shares",
            )
        ],
        [
            "tests/test_certify.py::test_level_bound_holds_on_sampled_states_of_box_and_omega",
            "tests/test_certify.py::test_volume_bounds_contain_the_exact_volume_of_omega",
            "tests/test_certify.py::test_level_upper_is_the_largest_level_of_a_corner",
            "tests/test_certify.py::test_lmi_is_certified_on_all_of_omega_without_disturbance",
            "tests/test_certify.py::test_a_bump_that_pushes_out_of_omega_is_falsified_there",
        ],
    ),
}

COUNTED = ("killed", "survived", "no tests", "timeout", "suspicious", "segfault")


def known_equivalents() -> set[str]:
    """Mutant names ``equivalents.md`` beside this file lists as equivalent (lines
    ``- `name`: reason`` or ``- `name`, `name`: reason``). Mutant numbers follow the
    code: after an edit of a module, its list needs a fresh look."""
    names = set()
    for line in EQUIVALENTS.read_text().splitlines():
        if line.lstrip().startswith("- `"):
            head = line.split("`: ", 1)[0] + "`"
            names |= set(re.findall(r"`([^`\s]+__mutmut_\d+)`", head))
    return names


def scratch_copy(target: Path, working_tree: bool) -> None:
    """The committed tree (HEAD), or with ``working_tree`` the working tree as it is
    (tracked and untracked files, not ignored ones), plus the built FMUs."""
    if target.exists():
        shutil.rmtree(target)
    target.mkdir(parents=True)
    if not working_tree:
        archive = subprocess.run(
            ["git", "-C", str(ROOT), "archive", "HEAD"], capture_output=True, check=True
        ).stdout
        subprocess.run(["tar", "-x", "-C", str(target)], input=archive, check=True)
    else:
        files = subprocess.run(
            ["git", "-C", str(ROOT), "ls-files", "-co", "--exclude-standard"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split("\n")
        for name in filter(None, files):
            source = ROOT / name
            if source.is_file():
                (target / name).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(source, target / name)
    shutil.copytree(ROOT / "fmus" / "build", target / "fmus" / "build")


def write_config(target: Path, module: str, tests: list[str]) -> None:
    package = module.split("/")[0]
    lines = [
        "[mutmut]",
        "source_paths =",
        f"    {package}",
        "only_mutate =",
        f"    {module}",
        "also_copy =",
        "    benchmark",
        "    agents",
        "    fmus/build",
        "    scenarios",
        "pytest_add_cli_args =",
        "    -p",
        "    no:cacheprovider",
        "    -q",
        "pytest_add_cli_args_test_selection =",
        *[f"    {t}" for t in tests],
        "timeout_multiplier = 10.0",
        "process_isolation = forkserver",
        "use_git_change_detection = false",
    ]
    (target / "setup.cfg").write_text("\n".join(lines) + "\n")


def mutmut(target: Path, *args: str, capture: bool = False) -> str:
    exe = Path(sys.executable).with_name("mutmut")
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1", "OMP_NUM_THREADS": "1"}
    out = subprocess.run(
        [str(exe), *args],
        cwd=target,
        env=env,
        capture_output=capture,
        text=True,
        check=False,
    )
    return out.stdout if capture else ""


def results(target: Path) -> dict[str, str]:
    text = mutmut(target, "results", "--all", "true", capture=True)
    pairs = re.findall(r"^\s+(\S+): (.+)$", text, flags=re.M)
    return dict(pairs)


def run_module(name: str, base: Path, jobs: int, working_tree: bool) -> tuple[Counter, list[str]]:
    module, patterns, tests = MODULES[name]
    target = base / name
    scratch_copy(target, working_tree)
    write_config(target, module, tests)
    started = time.time()
    print(f"== {name}: {module} (tests: {' '.join(tests)})", flush=True)
    mutmut(target, "run", "--max-children", str(jobs), *(patterns or []))
    status = results(target)
    if patterns:
        status = {k: v for k, v in status.items() if any(_match(k, p) for p in patterns)}
    counts = Counter(status.values())
    survivors = [k for k, v in status.items() if v != "killed" and v in COUNTED]
    counted = sum(counts[c] for c in COUNTED)
    score = counts["killed"] / counted if counted else float("nan")
    equivalent = known_equivalents()
    listed = [k for k in survivors if k in equivalent]
    print(
        f"== {name}: {counts['killed']}/{counted} killed ({100 * score:.1f} %), "
        f"{dict(counts)}; {len(listed)} of the {len(survivors)} survivors listed as "
        f"equivalent (equivalents.md), {time.time() - started:.0f} s",
        flush=True,
    )
    for key in survivors:
        tag = "equivalent (listed)" if key in equivalent else "NOT LISTED"
        print(f"[{tag}]", mutmut(target, "show", key, capture=True), flush=True)
    return counts, survivors


def _match(key: str, pattern: str) -> bool:
    import fnmatch

    return fnmatch.fnmatch(key, pattern)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("modules", nargs="*", help=f"some of {', '.join(MODULES)} (default all)")
    default_dir = Path(os.environ.get("MUTATE_DIR") or "/tmp/phydrl-mutate")
    parser.add_argument("--dir", type=Path, default=default_dir, help="scratch folder")
    parser.add_argument("--jobs", type=int, default=int(os.environ.get("MUTATE_JOBS") or 2))
    parser.add_argument(
        "--working-tree",
        action="store_true",
        help="mutate the working tree as it is (default: the last commit, HEAD)",
    )
    args = parser.parse_args()
    unknown = sorted(set(args.modules) - set(MODULES))
    if unknown:
        parser.error(f"unknown module(s) {unknown}: choose from {', '.join(MODULES)}")
    total: Counter = Counter()
    summary = []
    for name in args.modules or list(MODULES):
        counts, survivors = run_module(name, args.dir, args.jobs, args.working_tree)
        total += counts
        summary.append((name, counts, survivors))
    print("\n== summary")
    equivalent = known_equivalents()
    for name, counts, survivors in summary:
        counted = sum(counts[c] for c in COUNTED)
        score = 100 * counts["killed"] / counted if counted else float("nan")
        new = [k for k in survivors if k not in equivalent]
        print(
            f"{name:12s} {counts['killed']:4d}/{counted:<4d} {score:5.1f} %  "
            f"({len(survivors) - len(new)} listed equivalent, {len(new)} not listed)"
        )
        for key in new:
            print(f"    {key}")
    counted = sum(total[c] for c in COUNTED)
    if counted:
        score = 100 * total["killed"] / counted
        print(f"{'all':12s} {total['killed']:4d}/{counted:<4d} {score:5.1f} %")


if __name__ == "__main__":
    main()
