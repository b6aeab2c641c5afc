"""``make video RUN=...``: render one evaluation episode of a MuJoCo run to a GIF.

The episode is replayed, not read back: the cell's trained agent (``cells/<key>.agent``),
built on the run's safety design (``design.json``), drives a fresh environment of the
chosen test condition from the same start as the run's first random evaluation episode,
and every other control step is rendered off-screen (``MUJOCO_GL=egl``; 25 frames/s at
the A1's 50 Hz). Pillow writes the GIF (no ffmpeg needed) to
``<run>/videos/<cell>_<condition>.gif``.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from benchmark.errors import UserInputError
from benchmark.run_store import RunStore, atomic_write

if TYPE_CHECKING:
    from PIL.Image import Image

    from benchmark.run.scenario import Scenario

FRAME_EVERY = 2
SIZE = (240, 320)


def _replayable(run_dir: Path) -> tuple[RunStore, Scenario]:
    """The run's store and scenario, checked to be a MuJoCo run whose inputs have not
    changed since it was made (its agents would be replayed on others)."""
    from benchmark.run.fingerprint import fingerprint_of
    from benchmark.run.scenario import load_scenario

    store = RunStore(run_dir)
    if not (store.root / "manifest.json").is_file():
        raise UserInputError(run_dir, found="no manifest.json", expected="a run folder")
    manifest = store.manifest()
    scenario = load_scenario(manifest["source"], manifest["scenario"]["resolved_budget"]["name"])
    changes = fingerprint_of(scenario).changes_from(manifest)
    if changes:
        raise UserInputError(
            store.root / "manifest.json",
            field="fingerprint",
            found="changed since the run was made: " + "; ".join(changes),
            expected="the inputs the run was made with (its agents would be replayed on others)",
        )
    if scenario.plant.spec.kind != "a1":
        raise UserInputError(
            run_dir, field="plant", found=scenario.plant.name, expected="a MuJoCo plant (a1)"
        )
    return store, scenario


@dataclass(frozen=True)
class Replay:
    """The episode to render: the cell (its key and ``meta.json``), and the test
    condition by name and index."""

    key: str
    meta: dict[str, Any]
    condition: str
    index: int


def _chosen(store: RunStore, scenario: Scenario, cell: str | None, condition: str | None) -> Replay:
    """The cell (default: the first finished) and the test condition (default: the
    first) to replay, checked."""
    finished = sorted(store.finished())
    key = cell or (finished[0] if finished else None)
    if key not in finished:
        raise UserInputError(store.root, field="cell", found=key, expected=f"one of {finished}")
    names = [c.name for c in scenario.file.test_conditions]
    name = condition or names[0]
    if name not in names:
        raise UserInputError(store.root, field="condition", found=name, expected=f"one of {names}")
    meta = next(m for m in store.cell_meta() if m["key"] == key)
    return Replay(key, meta, name, names.index(name))


def _rendered_episode(store: RunStore, scenario: Scenario, replay: Replay) -> list[Image]:
    """The frames of the replayed episode, one every :data:`FRAME_EVERY` control steps."""
    import mujoco
    from PIL import Image

    from agents.registry import make_agent
    from benchmark.env.plant_env import PlantEnv
    from benchmark.run.episode import actions_checked, run_episode
    from benchmark.run.evaluation import episode_seed
    from benchmark.run.training import agent_context, agent_name

    entry = next(a for a in scenario.file.agents if a.name == replay.meta["agent"])
    seed = replay.meta["seed"]
    env = PlantEnv(
        scenario.plant,
        scenario.test_variations[replay.index].copies(),
        episode_steps=scenario.eval_episode_steps,
    )
    obs, _ = env.reset(seed=episode_seed(seed, replay.index, 0))
    agent = make_agent(entry.agent, agent_context(env, store.design(), entry, seed, 1))
    agent.load(store.cells / f"{replay.key}.agent")
    plant = env.plant
    renderer = mujoco.Renderer(plant.model, *SIZE)
    camera = mujoco.MjvCamera()
    camera.distance, camera.azimuth, camera.elevation = 1.4, 135.0, -20.0
    frames = []

    def render(t: int, action: np.ndarray) -> None:
        if t % FRAME_EVERY == 0:
            camera.lookat[:] = plant.data.qpos[:3]
            renderer.update_scene(plant.data, camera=camera)
            frames.append(Image.fromarray(np.asarray(renderer.render())))

    act = actions_checked(
        partial(agent.act, explore=False), agent_name(entry), "act", scenario.plant.spec.n_action
    )
    run_episode(env, act, obs, scenario.eval_episode_steps, on_step=render)
    renderer.close()
    env.close()
    return frames


def _write_gif(frames: list[Image], target: Path, period_ms: int) -> None:
    """``frames`` as a looping GIF at ``target``, ``period_ms`` milliseconds a frame."""

    def write(tmp: Path) -> None:
        buffer = io.BytesIO()
        frames[0].save(
            buffer,
            format="GIF",
            save_all=True,
            append_images=frames[1:],
            duration=period_ms,
            loop=0,
        )
        tmp.write_bytes(buffer.getvalue())

    atomic_write(target, write)


def render_run(
    run_dir: Path, out: Path | None = None, cell: str | None = None, condition: str | None = None
) -> Path:
    """Render one episode of ``run_dir`` and return the GIF's path."""
    store, scenario = _replayable(run_dir)
    replay = _chosen(store, scenario, cell, condition)
    frames = _rendered_episode(store, scenario, replay)
    target = out or store.root / "videos" / f"{replay.key}_{replay.condition}.gif"
    _write_gif(frames, target, int(round(1000 * scenario.plant.spec.control_period * FRAME_EVERY)))
    return target
