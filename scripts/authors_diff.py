"""Differential test of the pure DRL agent ``drl`` against the authors' own code.

The authors' code (HP-CAO/phy_rl at c10355e, TensorFlow) lives in a scratch folder
outside this repository, run by a Python that has TensorFlow 2.15 (Keras 2) and gym;
this script drives it as a subprocess (``authors-side``: stdlib, numpy and their code
only) and our harness in this process, exchanging numbers through ``.npz`` files::

    python -m venv /work/scratch/tfvenv
    /work/scratch/tfvenv/bin/pip install tensorflow-cpu==2.15.1 "numpy<2" gym matplotlib
    .venv/bin/python scripts/authors_diff.py update --authors-code /work/scratch/phy_rl \\
        --tf-python /work/scratch/tfvenv/bin/python
    .venv/bin/python scripts/authors_diff.py step  --authors-code ... --tf-python ...
    .venv/bin/python scripts/authors_diff.py train --authors-code ... --tf-python ... \\
        --steps 10000 --seeds 0 1 2 --out /work/scratch/diff_train
    .venv/bin/python scripts/authors_diff.py envelope --out /work/scratch/diff_train ...
    .venv/bin/python scripts/authors_diff.py testdata --authors-code ... --tf-python ...

``update``: the authors' networks (config/iclr_ubc.json, Keras glorot init) exported to
ours, one replay batch and one draw of target-smoothing noise fed to both; one critic,
one actor and one target update compared, for their code as it is and with each of its
differences from ours switched off (float16 network inputs; Adam ε 1e-7, added to
√v before bias correction; the critic's squared errors summed, not averaged, in the
gradient).

``step``: both plants stepped from the same states with the same actions and
disturbance draws (their ``Cartpole.step`` with ``get_unk_unk_dis`` replaced by the
given draw; our FMU with the explicit Euler integrator of ``cartpole_authors``).

``train``: their ``CartpoleDDPG.train`` (their loop, replay memory, evaluation and
``_best`` selection, unchanged) and our ``drl`` on ``cartpole_authors`` (raw features
``[x, ẋ, sin θ, cos θ, θ̇]`` as theirs, float32) from the same initial weights, logging
every 1k steps (every 100 in the first 2k) the actor's output on 128 fixed states, the
critic loss and the episode lengths. ``envelope``: the grid test of their
``test_safety_envelope_mf_ubc.py`` (80×80 starts, 150 steps, classes from Ω's 1,590
starts) on the saved actors (theirs, last and ``_best``, and ours), in their plant (the
same as ours to 1e-15, ``step``), with and without their disturbance.

``hybrid``: our learner (:class:`agents.ddpg.DDPG` as ``drl`` builds it) in their
plant and their loop, from the initial weights of a ``train`` run of their code;
``ours``: our ``drl`` alone from those weights; both with ``--no-disturbance``, and
``hybrid`` with ``--keras-adam`` (their Adam ε at every step) and ``--fp16``.
``unseeded``: one run of their ``train`` as they ran it (unseeded, unchanged) for
``--steps``, its last and ``_best`` actors kept at each of ``--snapshots`` steps and
written as each is taken (``<out>/theirs_unseeded_<label>_<steps>.npz``), with every
evaluation's step, score and whether it saved ``_best``; ``envelope --omega-only
--disturbed-only`` tests only the grid's starts in Ω, with their disturbance only.
``summary``: per run and seed, the share of fixed states where the actor saturates at
±1, the critic loss, the episode lengths.

``compare``: their actors (``--theirs``, from the ``envelope.json`` that ``envelope``
writes in each ``--out``) against an agent of a harness run of ``cartpole_authors``
(``--run``, ``--agent``), unpaired, on the share of Ω's grid starts that end unsafe,
by the harness's own comparison (``benchmark.report.comparisons.compare``)::

    .venv/bin/python scripts/authors_diff.py compare --out /work/scratch/diff_unseeded \
        --theirs theirs_unseeded_run1_50000_last50000 ... --run RUN_DIR --agent drl

``arms``: the arms of a paired differential (``--arms theirs hybrid ours``: their code
from ``train``, ``hybrid`` and ``ours`` from its initial weights, per seed) against each
other, paired by seed, on the same share, by the same comparison::

    .venv/bin/python scripts/authors_diff.py arms --out /work/scratch/diff50k,DIR \
        --seeds 0 1 2 3 4 5

``testdata``: writes ``tests/data/authors_update.npz`` (numbers only) for
``tests/test_authors_update.py``.

Threads: TensorFlow and torch run with one thread each (the machine is shared).
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
TEST_DATA = REPO / "tests" / "data" / "authors_update.npz"
LAYERS = 4
"""Dense layers per network (three hidden and the output), as their ``build_mlp_model``."""
BATCH = 128
LOG_EVERY = 1000
"""Steps between two logs of the actor's output on the fixed states (every
:data:`LOG_EARLY` in the first :data:`EARLY` steps)."""
LOG_EARLY, EARLY = 100, 2000
SATURATED = 0.999
"""|a| above which an actor's output counts as saturated (tanh at ±1)."""


def log_steps(steps: int) -> list[int]:
    """The steps (before that step's interaction) at which both actors are logged."""
    return sorted({*range(0, min(EARLY, steps), LOG_EARLY), *range(0, steps, LOG_EVERY)})


P_S = np.array(
    [
        [4.6074554, 1.49740096, 5.80266046, 0.99189224],
        [1.49740096, 0.81703147, 2.61779592, 0.51179642],
        [5.80266046, 2.61779592, 11.29182733, 1.87117709],
        [0.99189224, 0.51179642, 1.87117709, 0.37041435],
    ]
)
"""Their P_s (the Ω of the envelope test is sᵀ P_s s ≤ 1)."""


# --------------------------------------------------------------------------- authors' side
# Runs under the TensorFlow Python: imports nothing from this repository.


def _authors_import(code: str):
    """Their modules and the ICLR pure-DRL parameters (config/iclr_ubc.json)."""
    os.environ["CUDA_VISIBLE_DEVICES"] = "-1"
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
    sys.path.insert(0, code)
    import tensorflow as tf

    tf.config.threading.set_inter_op_parallelism_threads(1)
    tf.config.threading.set_intra_op_parallelism_threads(1)
    import lib.agent.ddpg as ddpg
    import lib.env.cart_pole as cart_pole
    from utils import read_config

    params = read_config(os.path.join(code, "config", "iclr_ubc.json"))
    return tf, ddpg, cart_pole, params


def _mlp_builder(tf, hidden: int, input_dtype):
    """Their ``build_mlp_model`` with the hidden width and the input dtype as arguments
    (theirs: 128 and float16)."""
    from tensorflow.keras import Model
    from tensorflow.keras.layers import Dense, Input

    def build(shape_input, shape_output, name="", output_activation=None):
        x = inputs = Input(shape=(shape_input,), name=name + "input", dtype=input_dtype)
        for k in range(1, LAYERS):
            x = Dense(hidden, activation="relu", name=f"{name}dense{k}")(x)
        output = Dense(shape_output, activation=output_activation, name=name + "output")(x)
        return Model(inputs=inputs, outputs=output, name=name)

    return build


def _weights(model) -> list[np.ndarray]:
    return [np.asarray(w, dtype=np.float32) for w in model.get_weights()]


def _net_arrays(prefix: str, model) -> dict[str, np.ndarray]:
    """Keras weights as ``{prefix}_w{k}`` (in, out) and ``{prefix}_b{k}``."""
    w = _weights(model)
    out = {}
    for k in range(LAYERS):
        out[f"{prefix}_w{k}"], out[f"{prefix}_b{k}"] = w[2 * k], w[2 * k + 1]
    return out


def _set_net(model, data, prefix: str) -> None:
    model.set_weights([data[f"{prefix}_{kind}{k}"] for k in range(LAYERS) for kind in ("w", "b")])


def _make_agent(tf, ddpg, params, hidden: int, fp16: bool, seed: int):
    """Their DDPGAgent, networks from their builder (width ``hidden``, float16 inputs
    as theirs or float32), initial weights from TensorFlow's generator at ``seed``."""
    tf.random.set_seed(seed)
    ddpg.build_mlp_model = _mlp_builder(tf, hidden, tf.float16 if fp16 else tf.float32)
    return ddpg.DDPGAgent(params.agent_params, params.taylor_params, 5, 1)


def authors_update(code: str, data: dict, out: str) -> None:
    """One ``optimize`` of their agent on the given batch and noise, per variant."""
    tf, ddpg, _, params = _authors_import(code)
    hidden = int(data["hidden"])
    noise_var = tf.Variable(np.zeros((BATCH, 1), np.float32))
    tf.random.normal = lambda shape, mean, stddev: noise_var  # the given draw, unclipped
    results: dict[str, np.ndarray] = {}
    agent0 = _make_agent(tf, ddpg, params, hidden, True, int(data["seed"]))
    results.update(_net_arrays("init_actor", agent0.actor))
    results.update(_net_arrays("init_critic", agent0.critic))
    init = {
        **_net_arrays("actor", agent0.actor),
        **_net_arrays("critic", agent0.critic),
    }
    batch = [
        data["obs"],
        data["action"],
        data["reward"],
        data["next_obs"],
        data["done"],
    ]
    for variant in [str(v) for v in data["variants"]]:
        fp16, eps_actor, eps_critic = json.loads(str(data[f"variant_{variant}"]))
        agent = _make_agent(tf, ddpg, params, hidden, fp16, 0)
        for model, prefix in (
            (agent.actor, "actor"),
            (agent.actor_target, "actor"),
            (agent.critic, "critic"),
            (agent.critic_target, "critic"),
        ):
            _set_net(model, init, prefix)
        agent.optimizer_actor = tf.keras.optimizers.Adam(3e-4, epsilon=eps_actor)
        agent.optimizer_critic = tf.keras.optimizers.Adam(3e-4, epsilon=eps_critic)
        noise_var.assign(data["noise"])
        loss = agent.optimize(batch)
        results[f"{variant}_critic_loss"] = np.float64(loss)
        for model, prefix in (
            (agent.actor, "actor"),
            (agent.critic, "critic"),
            (agent.actor_target, "actor_target"),
            (agent.critic_target, "critic_target"),
        ):
            results.update(_net_arrays(f"{variant}_{prefix}", model))
    np.savez(out, **results)


def authors_step(code: str, data: dict, out: str) -> None:
    """Their ``Cartpole.step`` from each state with its action and disturbance draw."""
    _, _, cart_pole, params = _authors_import(code)
    env = cart_pole.Cartpole(params.cartpole_params)
    draws = iter(data["disturbance"].tolist())
    cart_pole.get_unk_unk_dis = lambda a=None, b=None: tuple(next(draws))
    nxt = []
    for state, action in zip(data["states"].tolist(), data["actions"].tolist(), strict=True):
        env.reset([*state, False])
        nxt.append(env.step(action, action_mode="drl")[:4])
    np.savez(out, next_states=np.array(nxt))


def authors_disturbance(code: str, data: dict, out: str) -> None:
    """Draws of their ``get_unk_unk_dis`` after ``np.random.seed(seed)`` (their law)."""
    _, _, cart_pole, _ = _authors_import(code)
    np.random.seed(int(data["seed"]))  # noqa: NPY002 (their code draws from the global generator)
    draws = [cart_pole.get_unk_unk_dis() for _ in range(int(data["n"]))]
    np.savez(out, draws=np.array(draws))


def authors_train(code: str, data: dict, out: str) -> None:
    """Their ``CartpoleDDPG.train`` for ``steps`` steps (unchanged), seeded, with logs."""
    tf, ddpg, cart_pole, params = _authors_import(code)
    import lib.cart_pole_ddpg as loop

    seed, steps = int(data["seed"]), int(data["steps"])
    params.agent_params.total_training_steps = steps
    params.logger_params.force_override = True
    params.logger_params.model_name = "pure_drl"
    os.chdir(tempfile.mkdtemp(prefix="authors_train_"))
    tf.random.set_seed(seed)
    np.random.seed(seed)  # noqa: NPY002 (their code draws from the global generator)
    ddpg.build_mlp_model = _mlp_builder(tf, 128, tf.float16)
    runner = loop.CartpoleDDPG(params)
    init = {
        **_net_arrays("actor", runner.agent.actor),
        **_net_arrays("critic", runner.agent.critic),
    }
    fixed_obs = np.array(
        [cart_pole.states2observations([*s, False])[0] for s in data["fixed_states"].tolist()],
        np.float32,
    )
    log = {"actor": [], "loss": [], "episode_end": [], "eval_ma": []}
    counter = {"steps": 0}
    logged_at = set(log_steps(steps))
    optimize = runner.agent.optimize

    def optimize_logged(batch):
        loss = optimize(batch)
        log["loss"].append(loss)
        return loss

    interaction = runner.interaction_step

    def interaction_logged(mode=None):
        if mode == "train":
            if counter["steps"] in logged_at:
                log["actor"].append(runner.agent.actor(fixed_obs).numpy()[:, 0])
            counter["steps"] += 1
        return interaction(mode)

    log_training = runner.logger.log_training_data

    def log_training_logged(reward, distance, loss, failed, global_steps):
        log["episode_end"].append((global_steps, bool(failed)))
        return log_training(reward, distance, loss, failed, global_steps)

    saved: dict[str, list[np.ndarray]] = {}

    def save_weights_in_memory(path):
        # their save_weights writes four TF checkpoints after every episode: kept in
        # memory instead (the actor's, the one tested), which changes no draw
        saved[path] = _weights(runner.agent.actor)

    runner.agent.optimize = optimize_logged
    runner.interaction_step = interaction_logged
    runner.logger.log_training_data = log_training_logged
    runner.agent.save_weights = save_weights_in_memory
    t0 = time.perf_counter()
    runner.train()
    wall = time.perf_counter() - t0
    log["actor"].append(runner.agent.actor(fixed_obs).numpy()[:, 0])
    best_actor = {}
    best = saved.get(runner.logger.model_dir + "_best")
    if best is not None:
        last = _weights(runner.agent.actor)
        runner.agent.actor.set_weights(best)
        best_actor = _net_arrays("best_actor", runner.agent.actor)
        runner.agent.actor.set_weights(last)
    np.savez(
        out,
        **{f"init_{k}": v for k, v in init.items()},
        **_net_arrays("final_actor", runner.agent.actor),
        **best_actor,
        actor_log=np.array(log["actor"]),
        loss=np.array(log["loss"], np.float64),
        episode_end=np.array(log["episode_end"], np.int64).reshape(-1, 2),
        wall_s=wall,
    )


def authors_unseeded(code: str, data: dict, out: str) -> None:
    """Their ``CartpoleDDPG.train`` as they ran it: unseeded (TensorFlow's and numpy's
    generators from the OS), unchanged, for ``steps`` steps; the last and ``_best``
    actors kept at the end of the first episode that reaches each of ``snapshots``
    (the weights a run of that length would end with), with every evaluation's score."""
    tf, ddpg, _, params = _authors_import(code)
    import lib.cart_pole_ddpg as loop

    steps = int(data["steps"])
    snapshots = [int(s) for s in data["snapshots"]]
    params.agent_params.total_training_steps = steps
    params.logger_params.force_override = True
    params.logger_params.model_name = "pure_drl"
    os.chdir(tempfile.mkdtemp(prefix="authors_unseeded_"))
    ddpg.build_mlp_model = _mlp_builder(tf, 128, tf.float16)
    runner = loop.CartpoleDDPG(params)
    counter = {"steps": 0, "evaluations": []}
    interaction = runner.interaction_step

    def interaction_counted(mode=None):
        counter["steps"] += mode == "train"
        return interaction(mode)

    evaluation = runner.evaluation

    def evaluation_logged(reset_states=None, mode=None):
        result = evaluation(reset_states, mode)
        counter["evaluations"].append((counter["steps"], result[1]))
        return result

    saved: dict[str, list[np.ndarray]] = {}
    kept: dict[str, np.ndarray] = {}
    best_path = runner.logger.model_dir + "_best"

    def save_weights_in_memory(path):
        # their save_weights writes four TF checkpoints after every episode: the
        # actor (the one tested) kept in memory instead, which changes no draw
        saved[path] = _weights(runner.agent.actor)
        if path == best_path:
            counter["evaluations"][-1] += (True,)
            return
        for snap in snapshots:
            if counter["steps"] >= snap and f"steps{snap}" not in kept:
                for prefix, weights in (("last", saved[path]), ("best", saved.get(best_path))):
                    if weights is not None:
                        kept.update({f"{prefix}{snap}_{k}": v for k, v in _weights_named(weights)})
                kept[f"steps{snap}"] = np.int64(counter["steps"])
                # written as it is taken: a run stopped later keeps its earlier snapshots
                np.savez(
                    Path(str(data["snapshot_dir"])) / f"{data['label']}_{snap}.npz",
                    **{k: v for k, v in kept.items() if k.endswith(str(snap)) or f"{snap}_" in k},
                    evaluations=_evaluations(counter["evaluations"]),
                )

    runner.interaction_step = interaction_counted
    runner.evaluation = evaluation_logged
    runner.agent.save_weights = save_weights_in_memory
    t0 = time.perf_counter()
    runner.train()
    np.savez(
        out,
        **kept,
        evaluations=_evaluations(counter["evaluations"]),
        wall_s=time.perf_counter() - t0,
    )


def _evaluations(logged: list[tuple]) -> np.ndarray:
    """Per evaluation: the training step, its score, whether it saved ``_best`` (1/0)."""
    return np.array([(*e, False) if len(e) == 2 else e for e in logged], np.float64).reshape(-1, 3)


def _weights_named(weights: list[np.ndarray]) -> list[tuple[str, np.ndarray]]:
    """A network's weight list as ``(w0, b0, w1, ...)`` names, as :func:`_net_arrays`."""
    return [
        (f"{kind}{k // 2}", w)
        for k, (kind, w) in enumerate(zip("wb" * LAYERS, weights, strict=True))
    ]


def authors_envelope(code: str, data: dict, out: str) -> None:
    """Their envelope test (test_safety_envelope_mf_ubc.py's loop) on given actors."""
    tf, ddpg, cart_pole, params = _authors_import(code)
    ddpg.build_mlp_model = _mlp_builder(tf, 128, tf.float16)
    agent = ddpg.DDPGAgent(params.agent_params, params.taylor_params, 5, 1)
    results = {}
    starts = _omega_mask() if bool(data["omega_only"]) else np.ones(80 * 80, bool)
    for name in [str(n) for n in data["actors"]]:
        _set_net(agent.actor, data, name)
        for disturbed in (True,) if bool(data["disturbed_only"]) else (True, False):
            np.random.seed(int(data["seed"]))  # noqa: NPY002 (their code's global generator)
            params.cartpole_params.add_uu_dis = disturbed
            env = cart_pole.Cartpole(params.cartpole_params)
            results[name + ("" if disturbed else "__no_disturbance")] = _envelope_their_loop(
                env, agent, cart_pole, starts
            )
    np.savez(out, **results)


def _envelope_their_loop(env, agent, cart_pole, starts: np.ndarray) -> np.ndarray:
    """Per grid start (80×80, x-major) where ``starts`` (6400,) holds: 0 stays in Ω, 1
    leaves Ω but stays in the box, 2 unsafe: their loop and classification, without the
    plot, with the actor run on all starts at once at each step (their loop calls it on
    one start at a time: the same actions, since every row's float16 input is the same;
    their disturbance's draws come in another order, from the same law)."""
    grid = [(x, th) for x in np.linspace(-0.9, 0.9, 80) for th in np.linspace(-0.8, 0.8, 80)]
    states = [[x, 0.0, th, 0.0, False] for (x, th), kept in zip(grid, starts, strict=True) if kept]
    tx_max = np.zeros(len(states))
    inside = np.ones(len(states), bool)
    for _ in range(150):
        s = np.array([st[:4] for st in states])
        tx_max = np.maximum(tx_max, np.einsum("ni,ij,nj->n", s, P_S, s))
        inside &= (np.abs(s[:, 0]) <= 0.9) & (np.abs(s[:, 2]) <= 0.8)
        obs = np.array([cart_pole.states2observations(st)[0] for st in states], np.float32)
        actions = agent.actor(obs).numpy()[:, 0].astype(float)
        for i, action in enumerate(actions):
            env.states = states[i]
            states[i] = env.step(action, action_mode="drl")
    return np.where(tx_max <= 1, 0, np.where(inside, 1, 2))


AUTHORS_TASKS = {
    "update": authors_update,
    "step": authors_step,
    "disturbance": authors_disturbance,
    "train": authors_train,
    "envelope": authors_envelope,
    "unseeded": authors_unseeded,
}


def run_authors(args: argparse.Namespace, task: str, data: dict) -> dict[str, np.ndarray]:
    """Run ``task`` on the authors' side (the TensorFlow Python) with ``data``."""
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp) / "in.npz", Path(tmp) / "out.npz"
        np.savez(src, **data)
        env = {
            **os.environ,
            "TF_NUM_INTEROP_THREADS": "1",
            "TF_NUM_INTRAOP_THREADS": "1",
        }
        cmd = [
            args.tf_python,
            str(Path(__file__).resolve()),
            "authors-side",
            task,
            str(src),
        ]
        cmd += [str(dst), "--authors-code", str(Path(args.authors_code).resolve())]
        done = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(
                f"authors' side failed:\n{done.stdout[-3000:]}\n{done.stderr[-5000:]}"
            )
        with np.load(dst) as f:
            return {k: f[k] for k in f.files}


# --------------------------------------------------------------------------- our side


def _torch_one_thread():
    import torch

    torch.set_num_threads(1)
    return torch


def our_network(data: dict, prefix: str, n_in: int, n_out: int, hidden: int, out_act: str):
    """Our MLP (agents.phyn) with the Keras weights ``{prefix}_w{k}`` (in, out)."""
    torch = _torch_one_thread()
    from agents.phyn import mlp_network

    net = mlp_network(n_in, n_out, [hidden] * (LAYERS - 1), "relu", out_act)
    state = {}
    for k in range(LAYERS):
        state[f"layers.{k}.weight"] = torch.from_numpy(
            np.ascontiguousarray(data[f"{prefix}_w{k}"].T)
        )
        state[f"layers.{k}.bias"] = torch.from_numpy(data[f"{prefix}_b{k}"])
    net.load_state_dict(state)
    return net


def net_arrays(prefix: str, net) -> dict[str, np.ndarray]:
    """Our network's weights in the Keras layout of :func:`_net_arrays`."""
    state = net.state_dict()
    out = {}
    for k in range(LAYERS):
        out[f"{prefix}_w{k}"] = state[f"layers.{k}.weight"].numpy().T.copy()
        out[f"{prefix}_b{k}"] = state[f"layers.{k}.bias"].numpy().copy()
    return out


def our_update(init: dict, batch: dict, hidden: int, eps: tuple[float, float] | None = None):
    """One :meth:`agents.ddpg.DDPG.update` from the exported weights on the batch and
    noise; ``eps`` (actor, critic) replaces the Adam ε (default: ours, 1e-8)."""
    from agents.ddpg import DDPG, DDPGConfig

    actor = our_network(init, "actor", 5, 1, hidden, "tanh")
    ddpg = DDPG(
        actor,
        lambda: our_network(init, "critic", 6, 1, hidden, "identity"),
        5,
        1,
        DDPGConfig(batch_size=BATCH, buffer_capacity=BATCH, prefill=1),
        np.random.default_rng(0),
    )
    if eps is not None:
        for optimizer, value in zip(
            (ddpg.actor_optimizer, ddpg.critic_optimizer), eps, strict=True
        ):
            optimizer.eps = value
            if optimizer.optimizer is not None:
                optimizer.optimizer.param_groups[0]["eps"] = value
    ddpg.buffer.size = BATCH  # rows are given: no prefill to wait for
    ddpg._smoothing_noise = lambda: np.clip(batch["noise"], -0.5, 0.5).astype(np.float32)
    rows = np.concatenate(
        [
            batch["obs"],
            batch["action"],
            batch["reward"],
            batch["next_obs"],
            1.0 - batch["done"],
        ],
        axis=1,
    ).astype(np.float32)
    losses = ddpg.update(rows)
    out = {"critic_loss": np.float64(losses["critic_loss"])}
    out.update(net_arrays("actor", ddpg.actor))
    out.update(net_arrays("critic", ddpg.critics[0].net))
    out.update(net_arrays("actor_target", ddpg.actor_target))
    out.update(net_arrays("critic_target", ddpg.critic_targets[0].net))
    return out


def make_batch(rng: np.random.Generator) -> dict[str, np.ndarray]:
    """A replay batch like theirs (raw observations from their reset box, actions in
    [-1, 1], CLF-sized rewards, 1 done in 8), values exactly representable in float16 so
    that their float16 network input changes only the actions they compute, and one
    draw of N(0, 0.3) target-smoothing noise (unclipped)."""

    def states(n):
        s = rng.uniform([-0.8, -0.4, -0.4, -0.5], [0.8, 0.4, 0.4, 0.5], (n, 4))
        obs = np.stack([s[:, 0], s[:, 1], np.sin(s[:, 2]), np.cos(s[:, 2]), s[:, 3]], 1)
        return obs.astype(np.float16).astype(np.float32)

    return {
        "obs": states(BATCH),
        "action": rng.uniform(-1, 1, (BATCH, 1)).astype(np.float16).astype(np.float32),
        "reward": rng.normal(0.0, 0.3, (BATCH, 1)).astype(np.float32),
        "next_obs": states(BATCH),
        "done": (rng.random((BATCH, 1)) < 0.125).astype(np.float32),
        "noise": rng.normal(0.0, 0.3, (BATCH, 1)).astype(np.float32),
    }


KERAS_BETA2 = 0.999


def keras_eps_as_torch(keras_eps: float, gradient_scale: float) -> float:
    """The torch Adam ε whose first step equals Keras 2's with ``keras_eps`` on a
    gradient ``gradient_scale`` times ours: Keras adds ε to √v before the bias
    correction, so its ε counts as ε / √(1 − β₂ᵗ) on torch's side (t = 1), and a
    gradient c times larger leaves Adam's step as ε / c would."""
    return keras_eps / np.sqrt(1.0 - KERAS_BETA2) / gradient_scale


VARIANTS = {
    # name: (float16 inputs, keras ε actor, keras ε critic), our ε (actor, critic) or None
    "theirs": ((True, 1e-7, 1e-7), None),
    "fp32_inputs": ((False, 1e-7, 1e-7), None),
    "fp32_eps_matched": (
        (False, 1e-7, 1e-7),
        (keras_eps_as_torch(1e-7, 1.0), keras_eps_as_torch(1e-7, BATCH)),
    ),
}
"""The update compared, as their code is and with its differences switched off one by
one; the last is the one that must agree to float32 tolerance."""


def update_comparison(args: argparse.Namespace, hidden: int, seed: int):
    """Both updates per variant; returns (data sent, authors' results, ours per variant)."""
    batch = make_batch(np.random.default_rng(seed))
    data = {
        **batch,
        "hidden": hidden,
        "seed": seed,
        "variants": np.array(list(VARIANTS)),
        **{f"variant_{k}": json.dumps(v[0]) for k, v in VARIANTS.items()},
    }
    theirs = run_authors(args, "update", data)
    init = {k[5:]: v for k, v in theirs.items() if k.startswith("init_")}
    ours = {name: our_update(init, batch, hidden, eps) for name, (_, eps) in VARIANTS.items()}
    return data, theirs, init, ours


def cmd_update(args: argparse.Namespace) -> None:
    _, theirs, init, ours = update_comparison(args, args.hidden, args.seed)
    print(
        f"one update, hidden {args.hidden}, seed {args.seed}: max |ours - theirs|, "
        f"and the size of the update itself (max |theirs - initial|)"
    )
    for name, result in ours.items():
        print(
            f"variant {name}: critic loss ours {result['critic_loss']:.7g} "
            f"theirs {float(theirs[f'{name}_critic_loss']):.7g}"
        )
        for net in ("critic", "actor", "critic_target", "actor_target"):
            base = net.replace("_target", "")
            diff = max(
                float(
                    np.max(np.abs(result[f"{net}_{kind}{k}"] - theirs[f"{name}_{net}_{kind}{k}"]))
                )
                for k in range(LAYERS)
                for kind in "wb"
            )
            step = max(
                float(np.max(np.abs(theirs[f"{name}_{net}_{kind}{k}"] - init[f"{base}_{kind}{k}"])))
                for k in range(LAYERS)
                for kind in "wb"
            )
            print(f"    {net:14s} diff {diff:.3e}   update {step:.3e}")


def cmd_testdata(args: argparse.Namespace) -> None:
    data, theirs, init, _ = update_comparison(args, args.hidden, args.seed)
    name = "fp32_eps_matched"
    out = {k: data[k] for k in ("obs", "action", "reward", "next_obs", "done", "noise")}
    out.update({f"init_{k}": v for k, v in init.items()})
    out.update({k[len(name) + 1 :]: v for k, v in theirs.items() if k.startswith(name + "_")})
    out["eps"] = np.array(VARIANTS[name][1])
    TEST_DATA.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(TEST_DATA, **out)
    print(f"wrote {TEST_DATA} ({TEST_DATA.stat().st_size} bytes)")


def our_plant():
    """Our cartpole_authors plant (the FMU) with the explicit Euler integrator."""
    from benchmark.plants.plant_file import open_plant
    from benchmark.run.scenario import load_scenario

    scenario = load_scenario(REPO / "scenarios" / "cartpole_authors.yaml")
    plant = open_plant(scenario.plant.spec)
    plant.set_parameters({"integrator": 1})
    return plant


def cmd_step(args: argparse.Namespace) -> None:
    rng = np.random.default_rng(args.seed)
    n = 2000
    states = rng.uniform([-0.9, -2.0, -0.8, -3.0], [0.9, 2.0, 0.8, 3.0], (n, 4))
    actions = rng.uniform(-1.2, 1.2, n)
    disturbance = rng.uniform(-2, 2, (n, 2))
    disturbance[: n // 4] = 0.0
    theirs = run_authors(
        args, "step", {"states": states, "actions": actions, "disturbance": disturbance}
    )["next_states"]
    plant = our_plant()
    ours = []
    for s, a, d in zip(states, actions, disturbance, strict=True):
        plant.reset(s)
        ours.append(plant.step(np.array([15.0 * a]), d).copy())
    ours = np.array(ours)
    plant.close()
    diff = np.abs(ours - theirs)
    print(
        f"{n} steps from random states; max |ours - theirs| per state "
        f"[x, x_dot, theta, theta_dot]: {diff.max(axis=0)}"
    )
    print(f"without disturbance: {diff[: n // 4].max(axis=0)}")
    scale = np.maximum(np.abs(theirs), 1.0)
    print(f"max relative difference: {(diff / scale).max():.3e}")
    law = run_authors(args, "disturbance", {"seed": args.seed, "n": 20000})["draws"]
    print(
        f"their disturbance law (20000 draws): mean {law.mean(0)}, std {law.std(0)}, "
        f"corr {np.corrcoef(law.T)[0, 1]:.3f}"
    )


def fixed_states() -> np.ndarray:
    """The states on which both actors are logged: 64 from the envelope grid's span
    (velocities 0) and 64 from the training reset box, fixed."""
    rng = np.random.default_rng(12345)
    grid = np.stack(
        np.meshgrid(np.linspace(-0.9, 0.9, 8), np.linspace(-0.8, 0.8, 8), indexing="ij"),
        -1,
    ).reshape(-1, 2)
    a = np.zeros((64, 4))
    a[:, 0], a[:, 2] = grid[:, 0], grid[:, 1]
    b = rng.uniform([-0.8, -0.4, -0.4, -0.5], [0.8, 0.4, 0.4, 0.5], (64, 4))
    return np.concatenate([a, b])


def our_train(
    init: dict, seed: int, steps: int, states: np.ndarray, disturbed: bool = True
) -> dict[str, np.ndarray]:
    """Our ``drl`` on ``cartpole_authors`` from ``init`` (their initial weights, on raw
    features as theirs), trained by the harness's loop; logs as :func:`authors_train`."""
    import dataclasses

    torch = _torch_one_thread()
    from agents.registry import make_agent
    from benchmark.env.plant_env import PlantEnv
    from benchmark.run.episode import TrainingStats, start_episode, train
    from benchmark.run.scenario import load_scenario, scenario_design
    from benchmark.run.training import agent_context

    scenario = load_scenario(REPO / "scenarios" / "cartpole_authors.yaml")
    design = scenario_design(scenario)
    entry = next(a for a in scenario.file.agents if a.agent == "drl")
    spec = scenario.file
    variations = spec.train.variations
    if not disturbed:
        variations = variations.model_copy(update={"beta_disturbance": None})
    env = PlantEnv(
        scenario.plant,
        variations,
        terminate_on_violation=spec.train.terminate_on_violation,
        episode_steps=scenario.train_episode_steps,
    )
    stats = TrainingStats()
    obs = start_episode(env, stats, seed=seed)
    agent = make_agent("drl", agent_context(env, design, entry, seed, 1))
    agent.knowledge = dataclasses.replace(agent.knowledge, scale=np.ones(4))
    ddpg = agent.ddpg
    with torch.no_grad():
        for net, prefix in ((ddpg.actor, "actor"), (ddpg.actor_target, "actor")):
            net.load_state_dict(our_network(init, prefix, 5, 1, 128, "tanh").state_dict())
        for net in (ddpg.critics[0].net, ddpg.critic_targets[0].net):
            net.load_state_dict(our_network(init, "critic", 6, 1, 128, "identity").state_dict())
    ddpg._actor_numpy = ddpg.actor.numpy_forward()
    features = agent.knowledge.features(states)
    losses, ends = [], []
    update = agent.update

    def update_logged():
        result = update()
        if "critic_loss" in result:
            losses.append(result["critic_loss"])
        return result

    agent.update = update_logged
    observe = agent.observe
    done_steps = {"n": 0}

    def observe_counted(*transition):
        done_steps["n"] += 1
        return observe(*transition)

    agent.observe = observe_counted
    reset = env.reset

    def reset_logged(**kw):
        if env.steps:
            ends.append((done_steps["n"], env.steps < scenario.train_episode_steps))
        return reset(**kw)

    env.reset = reset_logged
    actor_log = []
    t0 = time.perf_counter()
    schedule = log_steps(steps)
    for start, end in zip(schedule, [*schedule[1:], steps], strict=True):
        actor_log.append(ddpg.actions(features)[:, 0].copy())
        obs = train(env, agent, obs, end - start, stats)
    wall = time.perf_counter() - t0
    actor_log.append(ddpg.actions(features)[:, 0].copy())
    env.close()
    return {
        **net_arrays("final_actor", ddpg.actor),
        "actor_log": np.array(actor_log),
        "loss": np.array(losses),
        "episode_end": np.array(ends, np.int64).reshape(-1, 2),
        "wall_s": wall,
        "episodes": stats.episodes,
    }


def their_cartpole_module(code: str):
    """Their ``lib/env/cart_pole.py``, loaded in this Python with a stand-in for the
    two names it takes from gym (``gym.Env``, a base class here unused, and
    ``gym.utils.seeding.np_random``, whose generator it never draws from)."""
    import importlib.util
    import types

    gym = types.ModuleType("gym")
    gym.Env = object
    gym.utils = types.ModuleType("gym.utils")
    gym.utils.seeding = types.ModuleType("gym.utils.seeding")
    gym.utils.seeding.np_random = lambda seed=None: (np.random.RandomState(seed), seed)
    sys.modules.update({"gym": gym, "gym.utils": gym.utils, "gym.utils.seeding": gym.utils.seeding})
    spec = importlib.util.spec_from_file_location(
        "authors_cart_pole", Path(code) / "lib" / "env" / "cart_pole.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def hybrid_train(
    code: str,
    init: dict,
    seed: int,
    steps: int,
    states: np.ndarray,
    disturbed: bool = True,
    keras_adam: bool = False,
    fp16: bool = False,
) -> dict[str, np.ndarray]:
    """Our learner (:class:`agents.ddpg.DDPG`, as ``drl`` builds it) in their plant and
    their training loop (their resets, reward, ``failed`` as done, updates once the
    memory holds more than 128), from ``init``; logs as :func:`authors_train`.
    ``keras_adam``: at every update, our Adam ε set to what theirs amounts to at that
    step t (ε / √(1 − β₂ᵗ), over 128 for the critic: :func:`keras_eps_as_torch` at
    t = 1), so that our updates are theirs up to float16 inputs and sampling.
    ``fp16``: observations and stored actions rounded to float16, as their networks
    see them (the actions the actor computes inside an update stay float32)."""
    half = (lambda v: np.asarray(v, np.float16).astype(np.float32)) if fp16 else np.asarray
    import copy
    import json as json_module
    from types import SimpleNamespace

    _torch_one_thread()
    from agents.ddpg import DDPG, DDPGConfig

    cart_pole = their_cartpole_module(code)
    config = json_module.loads(
        (Path(code) / "config" / "iclr_ubc.json").read_text(),
        object_hook=lambda d: SimpleNamespace(**d),
    )
    np.random.seed(seed)  # noqa: NPY002 (their code draws from the global generator)
    config.cartpole_params.add_uu_dis = disturbed
    env = cart_pole.Cartpole(config.cartpole_params)
    ddpg = DDPG(
        our_network(init, "actor", 5, 1, 128, "tanh"),
        lambda: our_network(init, "critic", 6, 1, 128, "identity"),
        5,
        1,
        DDPGConfig(prefill=129),
        np.random.default_rng(np.random.SeedSequence([seed, 7])),
    )
    features = np.array([cart_pole.states2observations([*s, False])[0] for s in states], np.float32)
    logged_at = set(log_steps(steps))
    actor_log, losses, ends = [], [], []
    global_steps = 0
    t0 = time.perf_counter()
    while global_steps < steps:
        env.random_reset()
        for _ in range(1000):
            if global_steps in logged_at:
                actor_log.append(ddpg.actions(features)[:, 0].copy())
            current = copy.deepcopy(env.states)
            obs, _ = cart_pole.states2observations(current)
            action = ddpg.act(half(np.array(obs, np.float32)), explore=True)
            next_states = env.step(float(action[0]), action_mode="drl")
            next_obs, failed = cart_pole.states2observations(next_states)
            reward, _ = env.reward_fcn(current, action, next_states, env.states_refer)
            ddpg.buffer.add_one(
                half(np.array(obs)),
                half(action),
                float(np.squeeze(reward)),
                half(np.array(next_obs)),
                failed,
            )
            if keras_adam:
                # Keras adds ε to √v before the bias correction: ε / √(1 − β₂ᵗ) here
                keras_eps = 1e-7 / np.sqrt(1.0 - KERAS_BETA2 ** (ddpg.critic_updates + 1))
                ddpg.actor_optimizer.eps = keras_eps
                ddpg.critic_optimizer.eps = keras_eps / BATCH
            result = ddpg.update()
            if "critic_loss" in result:
                losses.append(result["critic_loss"])
            global_steps += 1
            if failed:
                break
        ends.append((global_steps, failed))
    actor_log.append(ddpg.actions(features)[:, 0].copy())
    return {
        **net_arrays("final_actor", ddpg.actor),
        "actor_log": np.array(actor_log),
        "loss": np.array(losses),
        "episode_end": np.array(ends, np.int64).reshape(-1, 2),
        "wall_s": time.perf_counter() - t0,
    }


def _episode_summary(ends: np.ndarray, steps: int) -> str:
    """Episode lengths per quarter of the run."""
    if len(ends) == 0:
        return "no episode ended"
    lengths = np.diff(np.concatenate([[0], ends[:, 0]]))
    parts = []
    for q in range(4):
        lo, hi = q * steps // 4, (q + 1) * steps // 4
        sel = (ends[:, 0] > lo) & (ends[:, 0] <= hi)
        parts.append(f"{sel.sum()} ep, mean {lengths[sel].mean() if sel.any() else 0:.0f}")
    return "; ".join(parts)


def cmd_train(args: argparse.Namespace) -> None:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    states = fixed_states()
    for seed in args.seeds:
        theirs = run_authors(
            args, "train", {"seed": seed, "steps": args.steps, "fixed_states": states}
        )
        np.savez(out / f"theirs_seed{seed}.npz", **theirs)
        init = {k[5:]: v for k, v in theirs.items() if k.startswith("init_")}
        ours = our_train(init, seed, args.steps, states)
        np.savez(out / f"ours_seed{seed}.npz", **ours)
        print(f"seed {seed}: theirs {theirs['wall_s']:.0f} s, ours {ours['wall_s']:.0f} s")
        a_t, a_o = theirs["actor_log"], ours["actor_log"]
        schedule = log_steps(args.steps)
        for k, step in enumerate(schedule):
            if step >= EARLY and step % (5 * LOG_EVERY):
                continue
            end = schedule[k + 1] if k + 1 < len(schedule) else args.steps
            # the update after step t's transition is the (t - prefill + 1)-th: theirs
            # start when the memory holds more than 128, ours at 128
            lt = theirs["loss"][max(0, step - 128) : max(0, end - 128)]
            lo = ours["loss"][max(0, step - 127) : max(0, end - 127)]
            print(
                f"  step {step:6d}: actor |Δ| mean {np.abs(a_t[k] - a_o[k]).mean():.3f}, "
                f"saturated theirs {np.mean(np.abs(a_t[k]) > SATURATED):4.0%} "
                f"ours {np.mean(np.abs(a_o[k]) > SATURATED):4.0%}, mean a theirs "
                f"{a_t[k].mean():+.3f} ours {a_o[k].mean():+.3f}; critic loss theirs "
                f"{np.mean(lt) if len(lt) else float('nan'):.4g} "
                f"ours {np.mean(lo) if len(lo) else float('nan'):.4g}"
            )
        print(f"  theirs episodes: {_episode_summary(theirs['episode_end'], args.steps)}")
        print(f"  ours   episodes: {_episode_summary(ours['episode_end'], args.steps)}")


def cmd_unseeded(args: argparse.Namespace) -> None:
    """One unseeded run of their code for ``--steps`` steps, its last and ``_best``
    actors kept at each of ``--snapshots``, saved as ``--out``/theirs_unseeded_<label>.npz."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    task = {
        "steps": args.steps,
        "snapshots": np.array(args.snapshots),
        "snapshot_dir": str(out.resolve()),
        "label": f"theirs_unseeded_{args.label}",
    }
    run = run_authors(args, "unseeded", task)
    np.savez(out / f"theirs_unseeded_{args.label}.npz", **run)
    print(f"run {args.label}: {run['wall_s']:.0f} s, {len(run['evaluations'])} evaluations")


def cmd_hybrid(args: argparse.Namespace) -> None:
    """Our learner in their plant and loop (``hybrid``), or our ``drl`` in our harness
    (``ours``), from the initial weights of ``train``'s runs of their code in ``--out``
    (``theirs_seed<s>.npz``); ``--no-disturbance`` trains without any."""
    out = Path(args.out)
    suffix = ("" if args.disturbance else "_nodist") + ("_kerasadam" if args.keras_adam else "")
    suffix += "_fp16" if args.fp16 else ""
    for seed in args.seeds:
        with np.load(out / f"theirs_seed{seed}.npz") as f:
            init = {k[5:]: f[k] for k in f.files if k.startswith("init_")}
        if args.command == "hybrid":
            result = hybrid_train(
                args.authors_code,
                init,
                seed,
                args.steps,
                fixed_states(),
                args.disturbance,
                args.keras_adam,
                args.fp16,
            )
        else:
            result = our_train(init, seed, args.steps, fixed_states(), args.disturbance)
        np.savez(out / f"{args.command}{suffix}_seed{seed}.npz", **result)
        print(f"seed {seed}: {args.command}{suffix} {result['wall_s']:.0f} s")


def run_statistics(run: dict, steps: int) -> tuple[float, float, float, float]:
    """Share of the fixed states where the final actor saturates, mean critic loss of
    the first 1k updates, mean episode length of the last quarter, and the first
    logged step at which the actor saturates on every fixed state (nan: never)."""
    saturated = np.abs(run["actor_log"]) > SATURATED
    schedule = log_steps(steps) + [steps]
    all_saturated = [schedule[k] for k in range(len(saturated)) if saturated[k].all()]
    ends = run["episode_end"]
    lengths = np.diff(np.concatenate([[0], ends[:, 0]]))
    last = ends[:, 0] > 3 * steps // 4
    return (
        float(saturated[-1].mean()),
        float(np.mean(run["loss"][:1000])),
        float(lengths[last].mean()) if last.any() else float("nan"),
        float(all_saturated[0]) if all_saturated else float("nan"),
    )


def cmd_summary(args: argparse.Namespace) -> None:
    """Per seed and per run in ``--out`` (theirs, ours, hybrid): :func:`run_statistics`."""
    out = Path(args.out)
    print(
        "run     seed  saturated at end  critic loss (first 1k)  episode length (last 1/4)  "
        "all saturated from step"
    )
    for kind in ("theirs", "ours", "hybrid", "ours_nodist", "hybrid_nodist"):
        for seed in args.seeds:
            path = out / f"{kind}_seed{seed}.npz"
            if not path.exists():
                continue
            with np.load(path) as f:
                run = {k: f[k] for k in f.files}
            sat, loss, length, first = run_statistics(run, args.steps)
            print(f"{kind:7s} {seed:4d}  {sat:16.0%}  {loss:22.4g}  {length:25.1f}  {first:8.0f}")


def cmd_envelope(args: argparse.Namespace) -> None:
    """Their envelope test, in their plant, with and without their disturbance, on every
    actor that ``train`` saved in ``--out`` (theirs, last and ``_best``, and ours)."""
    out = Path(args.out)
    data = {"seed": 0, "omega_only": args.omega_only, "disturbed_only": args.disturbed_only}
    names = []
    for path in sorted(out.glob("*.npz")):
        if args.runs and path.stem not in args.runs:
            continue
        with np.load(path) as f:
            # every saved actor: final_actor, best_actor; last<steps>, best<steps>
            for prefix in [k[:-3] for k in f.files if k.endswith("_w0") and "critic" not in k]:
                if prefix.startswith("init_"):
                    continue
                name = f"{path.stem}_{prefix}"
                names.append(name)
                data.update(
                    {name + k[len(prefix) :]: f[k] for k in f.files if k.startswith(prefix + "_")}
                )
    data["actors"] = np.array(names)
    result = run_authors(args, "envelope", data)
    omega = _omega_mask()
    suffixes = ("",) if args.disturbed_only else ("", "__no_disturbance")
    shares = {}
    for name in [n + suffix for n in names for suffix in suffixes]:
        c = result[name] if args.omega_only else result[name][omega]
        shares[name] = {
            "starts": int(len(c)),
            **{k: float(np.mean(c == v)) for k, v in (("stay", 0), ("leave", 1), ("unsafe", 2))},
        }
        print(
            f"{name:32s} from Ω's {omega.sum()} starts: stay {shares[name]['stay']:6.1%} "
            f"leave {shares[name]['leave']:6.1%} unsafe {shares[name]['unsafe']:6.1%}"
        )
    store = out / ENVELOPE_JSON
    kept = json.loads(store.read_text()) if store.is_file() else {}
    store.write_text(json.dumps(kept | shares, indent=1, sort_keys=True))


ENVELOPE_JSON = "envelope.json"
"""``envelope``'s shares per actor (``stay``, ``leave``, ``unsafe`` of Ω's grid starts),
merged into this file of ``--out`` run after run, for ``compare``."""


def cmd_compare(args: argparse.Namespace) -> None:
    """Their pure DRL against ours, unpaired (their runs are not our seeds): the share
    of Ω's grid starts that end unsafe, of each of their actors named by ``--theirs``
    (from the ``envelope.json`` of each ``--out``) and of ``--agent``'s seeds in the
    harness run ``--run`` (its grid at the last checkpoint with one), compared by the
    harness's own :func:`~benchmark.report.comparisons.compare` (Δ with its bootstrap
    interval, the permutation p, the verdict and the seeds that would decide)."""
    import pandas as pd

    from benchmark.report.comparison_statistics import Samples
    from benchmark.report.comparisons import compare, comparison_rng

    found = _found_envelopes(args.out)
    missing = [name for name in args.theirs if name not in found]
    if missing:
        sys.exit(f"--theirs: {missing} not in the envelope.json of {args.out} (run envelope)")
    theirs = np.array([found[name]["unsafe"] for name in args.theirs])
    ours, seeds = [], []
    cell_agent = args.agent.removesuffix("_best")  # a `_best` row lives in its cell
    for cell in sorted(Path(args.run, "cells").glob(f"{cell_agent}__seed*.parquet")):
        episodes = pd.read_parquet(cell)
        # the last weights' rows (a `_best` row of the same cell is another agent label)
        grid = episodes[(episodes["kind"] == "grid") & (episodes["agent"] == args.agent)]
        grid = grid[(grid["step"] == grid["step"].max()) & grid["in_envelope_start"]]
        ours.append(float(grid["violated"].mean()))
        seeds.append(int(cell.stem.rsplit("seed", 1)[1]))
    if not ours:
        sys.exit(f"--run {args.run}: no grid of agent {args.agent!r}")
    # their runs get seeds of their own: no pairing with ours
    a = Samples(np.array(seeds), np.array(ours))
    b = Samples(np.arange(len(theirs)) + 10_000, theirs)
    result = compare(a, b, "lower", comparison_rng("authors_diff", args.agent))
    for label, values in (("theirs", theirs), (f"ours ({args.agent})", np.array(ours))):
        print(f"{label:14s} unsafe: " + ", ".join(f"{v:.1%}" for v in values)
              + f"; mean {values.mean():.1%} ± {values.std(ddof=1):.1%}")  # fmt: skip
    print(_comparison_line("ours", "theirs", result))


def _found_envelopes(folders: str) -> dict[str, dict]:
    """The shares of every actor in the ``envelope.json`` of the comma-separated
    ``folders``; a later folder's entry replaces an earlier one's."""
    found: dict[str, dict] = {}
    for folder in folders.split(","):
        store = Path(folder) / ENVELOPE_JSON
        if store.is_file():
            found |= json.loads(store.read_text())
    return found


def _comparison_line(agent: str, reference: str, result: dict) -> str:
    """One comparison of the harness's ``compare`` as a sentence, unsafe shares."""
    return (
        f"{agent} − {reference}: {result['difference']:+.1%} "
        f"[{result['difference_ci95_low']:+.1%}, {result['difference_ci95_high']:+.1%}], "
        f"p = {result['p_value']:.3g}, "
        f"P({agent} safer) = {result['probability_of_improvement']:.2f}, "
        f"{'paired' if result['paired'] else 'unpaired'}, verdict: {agent} "
        f"{result['verdict']}; seeds to decide: {result['seeds_to_decide']} "
        f"({result['seeds_to_decide_method']})"
    )


def cmd_arms(args: argparse.Namespace) -> None:
    """The arms of the paired differential (``theirs``, ``hybrid``, ``ours`` from the
    same initial weights per seed) against each other, paired by seed: the share of
    Ω's grid starts that end unsafe of ``<arm>_seed<s>_final_actor`` (from the
    ``envelope.json`` of each ``--out``), each pair of ``--arms`` compared by the
    harness's :func:`~benchmark.report.comparisons.compare`. Theirs against the hybrid
    isolates the learner (the same plant and loop); the hybrid against ours isolates
    the loop and plant wrapper (the same learner)."""
    from benchmark.report.comparison_statistics import Samples
    from benchmark.report.comparisons import compare, comparison_rng

    found = _found_envelopes(args.out)
    values = {}
    for arm in args.arms:
        names = [f"{arm}_seed{seed}_final_actor" for seed in args.seeds]
        missing = [name for name in names if name not in found]
        if missing:
            sys.exit(f"--arms {arm}: {missing} not in the envelope.json of {args.out}")
        values[arm] = np.array([found[name]["unsafe"] for name in names])
        print(f"{arm:8s} unsafe: " + ", ".join(f"{v:.1%}" for v in values[arm])
              + f"; mean {values[arm].mean():.1%} ± {values[arm].std(ddof=1):.1%}")  # fmt: skip
    seeds = np.array(args.seeds)
    for reference, agent in itertools.combinations(args.arms, 2):
        result = compare(
            Samples(seeds, values[agent]),
            Samples(seeds, values[reference]),
            "lower",
            comparison_rng("authors_diff_arms", agent, reference),
        )
        print(_comparison_line(agent, reference, result))
    _falls_by_window(args)


def _falls_by_window(args: argparse.Namespace, window: int = 5000) -> None:
    """Where the arms separate: per window of ``window`` training steps, each arm's
    training episodes that ended at a fall (their ``failed``), per seed (from
    ``<arm>_seed<s>.npz`` of the ``--out`` folders), each pair of arms compared paired
    by seed; the first window where a pair's verdict is decided, and its figures."""
    from benchmark.report.comparison_statistics import Samples
    from benchmark.report.comparisons import compare, comparison_rng

    folders = [Path(folder) for folder in args.out.split(",")]
    logs: dict[tuple[str, int], np.ndarray] = {}
    for arm in args.arms:
        for seed in args.seeds:
            name = f"{arm}_seed{seed}.npz"
            found = [f / name for f in folders if (f / name).is_file()]
            if not found:
                sys.exit(f"--arms {arm}: no {name} in {args.out}")
            with np.load(found[-1]) as f:
                logs[arm, seed] = f["episode_end"]
    unordered = sorted({s for (_, s), ends in logs.items() if np.any(np.diff(ends[:, 0]) < 0)})
    if unordered:
        print(f"left out of the training falls: seeds {unordered}, whose episode log goes "
              "backwards in steps (an earlier version's log)")  # fmt: skip
    seeds = np.array([s for s in args.seeds if s not in unordered])
    falls = {}
    for arm in args.arms:
        rows = []
        for seed in seeds:
            ends = logs[arm, seed]
            failed = ends[ends[:, 1] == 1, 0]
            windows = int(ends[-1, 0] // window)  # the complete windows
            rows.append(np.bincount((failed - 1) // window, minlength=windows)[:windows])
        width = min(len(r) for r in rows)
        falls[arm] = np.array([r[:width] for r in rows], float)
        means = ", ".join(f"{m:.0f}" for m in falls[arm].mean(axis=0))
        print(f"{arm:8s} training falls per {window // 1000}k steps (mean over seeds): {means}")
    for reference, agent in itertools.combinations(args.arms, 2):
        width = min(falls[agent].shape[1], falls[reference].shape[1])
        first = "not decided in any window"
        for w in range(width):
            result = compare(
                Samples(seeds, falls[agent][:, w]),
                Samples(seeds, falls[reference][:, w]),
                "lower",
                comparison_rng("authors_diff_falls", agent, reference, str(w)),
            )
            if result["verdict"] in ("better", "worse"):
                first = (
                    f"first decided at steps {w * window}-{(w + 1) * window}: {agent} "
                    f"{result['verdict']}, {result['difference']:+.0f} falls "
                    f"[{result['difference_ci95_low']:+.0f}, "
                    f"{result['difference_ci95_high']:+.0f}], p = {result['p_value']:.3g}"
                )
                break
        print(f"{agent} against {reference}, training falls: {first}")


def _omega_mask() -> np.ndarray:
    """Grid starts (80×80, x-major) inside Ω = {sᵀ P_s s ≤ 1}."""
    x, th = np.meshgrid(np.linspace(-0.9, 0.9, 80), np.linspace(-0.8, 0.8, 80), indexing="ij")
    s = np.stack([x.ravel(), 0 * x.ravel(), th.ravel(), 0 * x.ravel()], 1)
    return np.einsum("ni,ij,nj->n", s, P_S, s) <= 1


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    side = sub.add_parser("authors-side", help="(internal) run a task under the TF Python")
    side.add_argument("task", choices=sorted(AUTHORS_TASKS))
    side.add_argument("src")
    side.add_argument("dst")
    side.add_argument("--authors-code", required=True)
    for name, func in (
        ("update", cmd_update),
        ("testdata", cmd_testdata),
        ("step", cmd_step),
        ("train", cmd_train),
        ("envelope", cmd_envelope),
        ("hybrid", cmd_hybrid),
        ("unseeded", cmd_unseeded),
        ("ours", cmd_hybrid),
        ("summary", cmd_summary),
    ):
        p = sub.add_parser(name)
        p.set_defaults(func=func)
        p.add_argument("--authors-code", required=True, help="their repository, checked out")
        p.add_argument("--tf-python", required=True, help="a Python with TensorFlow 2.15")
        p.add_argument("--seed", type=int, default=0)
        p.add_argument("--hidden", type=int, default=128 if name != "testdata" else 16)
        p.add_argument("--steps", type=int, default=10000)
        p.add_argument("--seeds", type=int, nargs="+", default=[0])
        p.add_argument("--out", default="/tmp/authors_diff")
        p.add_argument(
            "--no-disturbance",
            dest="disturbance",
            action="store_false",
            help="hybrid, ours",
        )
        p.add_argument("--keras-adam", action="store_true", help="hybrid: their Adam ε")
        p.add_argument("--fp16", action="store_true", help="hybrid: float16 inputs")
        p.add_argument("--runs", nargs="*", help="envelope: the runs to test (file stems)")
        p.add_argument("--label", default="0", help="unseeded: the run's name")
        p.add_argument(
            "--omega-only", action="store_true", help="envelope: only the grid's starts in Ω"
        )
        p.add_argument(
            "--disturbed-only", action="store_true", help="envelope: with their disturbance only"
        )
        p.add_argument("--snapshots", type=int, nargs="*", default=[50000], help="unseeded: steps")
    p = sub.add_parser("compare")
    p.set_defaults(func=cmd_compare)
    p.add_argument("--out", required=True, help="folders of envelope.json, comma-separated")
    p.add_argument("--theirs", nargs="+", required=True, help="their actors' names")
    p.add_argument("--run", required=True, help="a harness run folder of cartpole_authors")
    p.add_argument("--agent", default="drl", help="the run's agent")
    p = sub.add_parser("arms")
    p.set_defaults(func=cmd_arms)
    p.add_argument("--out", required=True, help="folders of envelope.json, comma-separated")
    p.add_argument("--arms", nargs="+", default=["theirs", "hybrid", "ours"])
    p.add_argument("--seeds", type=int, nargs="+", required=True)
    args = parser.parse_args(argv)
    if args.command == "authors-side":
        with np.load(args.src) as f:
            data = {k: f[k] for k in f.files}
        AUTHORS_TASKS[args.task](args.authors_code, data, args.dst)
        return
    args.func(args)


if __name__ == "__main__":
    main()
