"""The package's own API: experts, expert data, policies, run_hw1, and its errors. Expert
files come from MJIL_EXPERTS, experts/ or ../shared/experts (skipped, saying so, when absent,
unless MJIL_REQUIRE_EXPERTS is set)."""

import os
import pickle
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import mjil
from conftest import ROOT, need_experts

# The command line built with the same profile as this package (./scripts/test: dev).
BIN = Path(os.environ.get("MJIL_BIN_DIR", ROOT / "target" / "release"))


def test_expert_acts_as_the_course_loader_computes(tmp_path):
    d = need_experts()
    expert = mjil.load_expert(d / "Hopper.pkl")
    assert (expert.obs_dim, expert.act_dim) == (11, 3)
    # The reference: tests/expert_numpy.py, CS285's policy formula in float64 numpy.
    out = tmp_path / "ref.npz"
    subprocess.run([sys.executable, str(ROOT / "tests" / "expert_numpy.py"), str(d / "Hopper.pkl"),
                    str(d / "expert_data_Hopper-v4.pkl"), str(out)], check=True)
    ref = np.load(out)
    got = expert(ref["obs"])
    assert got.shape == ref["actions"].shape and got.dtype == np.float64
    assert np.abs(got - ref["actions"]).max() < 1e-4  # float32 inference, as the course's
    assert np.array_equal(expert(ref["obs"][3]), got[3])


def test_an_expert_takes_narrower_and_wider_observations_as_the_command_line_does(tmp_path):
    # A synthetic 111-wide expert (as Ant.pkl, trained with contact forces) on Ant-v4's 27-wide
    # observations: zero-padded, as the course's loader and `mjil expert` do; wider rows are
    # truncated. One rule, in Rust (ExpertPolicy::act_batch).
    rng = np.random.default_rng(0)
    w, h, a = 111, 16, 8
    policy = {"nonlin_type": "tanh", "GaussianPolicy": {
        "obsnorm": {"Standardizer": {"mean_1_D": rng.standard_normal((1, w)), "meansq_1_D": rng.random((1, w)) + 2}},
        "hidden": {"FeedforwardNet": {"layer_0": {"AffineLayer": {"W": rng.standard_normal((w, h)),
                                                                  "b": rng.standard_normal((1, h))}}}},
        "out": {"AffineLayer": {"W": rng.standard_normal((h, a)), "b": rng.standard_normal((1, a))}},
        "logstdevs_1_Da": np.zeros((1, a))}}
    path = tmp_path / "wide.pkl"
    path.write_bytes(pickle.dumps(policy, protocol=2))
    expert = mjil.load_expert(path)
    assert expert.obs_dim == 111
    obs = gym.make("mjil/Ant-v4").reset(seed=0)[0]
    assert obs.shape == (27,)
    padded = np.concatenate([obs, np.zeros(84)])
    assert np.array_equal(expert(obs), expert(padded))
    assert np.array_equal(expert(np.stack([obs, obs])), expert(np.stack([padded, padded])))
    wider = np.concatenate([padded, rng.standard_normal(5)])
    assert np.array_equal(expert(wider), expert(padded))
    with pytest.raises(ValueError, match="obs_dim"):
        expert(np.zeros((2, 0)))


def test_expert_rollout_in_the_registered_env_reaches_the_reference_return():
    d = need_experts()
    expert = mjil.load_expert(d / "Hopper.pkl")
    env = gym.make("mjil/Hopper-v4")
    obs, _ = env.reset(seed=0)
    total, done = 0.0, False
    while not done:
        obs, r, term, trunc, _ = env.step(expert(obs))
        total += r
        done = term or trunc
    assert total > 3000, total  # CS285's Hopper expert: about 3720


def test_a_refused_pickle_raises_with_the_command_lines_message(tmp_path):
    evil = tmp_path / "evil.pkl"
    evil.write_bytes(b"cos\nsystem\n(S'touch " + str(tmp_path / "pwned").encode() + b"'\ntR.")
    with pytest.raises(mjil.InputError) as e:
        mjil.load_expert(evil)
    assert not (tmp_path / "pwned").exists()
    cli = subprocess.run([str(BIN / "mjil"), "expert", "--expert_policy_file", str(evil),
                          "--env", "Hopper-v4"], capture_output=True, text=True)
    assert cli.returncode == 2
    assert str(e.value) in cli.stderr, (str(e.value), cli.stderr)
    assert "os.system" in str(e.value) or "posix.system" in str(e.value)
    with pytest.raises(mjil.InputError, match="no-such.pkl"):
        mjil.load_expert(tmp_path / "no-such.pkl")


def test_paths_round_trip_and_load_in_plain_python(tmp_path):
    d = need_experts()
    paths = mjil.load_paths(d / "expert_data_Hopper-v4.pkl")
    raw = pickle.load(open(d / "expert_data_Hopper-v4.pkl", "rb"))
    assert len(paths) == len(raw)
    for k in ("observation", "action", "reward", "next_observation", "terminal"):
        assert np.array_equal(paths[0][k], raw[0][k]) and paths[0][k].dtype == raw[0][k].dtype, k
    out = tmp_path / "copy.pkl"
    mjil.save_paths(out, paths[:2])
    back = pickle.load(open(out, "rb"))
    assert len(back) == 2 and np.array_equal(back[1]["action"], raw[1]["action"])
    assert "executed_action" not in back[0]
    # DART-style data keeps the noisy actions the env was given beside the labels.
    noisy = dict(paths[0], executed_action=paths[0]["action"].astype(np.float64) + 0.1)
    mjil.save_paths(tmp_path / "noisy.npz", [noisy])
    (again,) = mjil.load_paths(tmp_path / "noisy.npz")
    assert np.array_equal(again["executed_action"], noisy["executed_action"])
    bad = dict(paths[0], action=np.full_like(paths[0]["action"], np.nan))
    with pytest.raises(mjil.InputError, match=r"paths\[0\]\.action"):
        mjil.save_paths(tmp_path / "bad.pkl", [bad])
    assert not (tmp_path / "bad.pkl").exists()


def test_run_hw1_in_process_returns_the_logdir_and_metrics_and_its_policy_loads(tmp_path):
    d = need_experts()
    logdir, metrics = mjil.run_hw1(
        expert_policy_file=str(d / "Hopper.pkl"), expert_data=str(d / "expert_data_Hopper-v4.pkl"),
        env_name="Hopper-v4", exp_name="py", n_iter=1, num_agent_train_steps_per_iter=200,
        eval_batch_size=1000, video_log_freq=-1, output_dir=str(tmp_path), save_params=True)
    assert logdir.parent == tmp_path and logdir.name.startswith("q1_py_Hopper-v4")
    assert (logdir / "metrics.csv").is_file()
    assert metrics["itr"] == 0 and metrics["Eval_AverageReturn"] > 0
    assert metrics["Initial_DataCollection_AverageReturn"] > 3000
    # The same numbers as the command line with the same flags (one seed, same code).
    cli = subprocess.run([str(BIN / "run_hw1"), "-epf", str(d / "Hopper.pkl"),
                          "-ed", str(d / "expert_data_Hopper-v4.pkl"), "-env", "Hopper-v4", "-exp", "py",
                          "--n_iter", "1", "--num_agent_train_steps_per_iter", "200", "--eval_batch_size", "1000",
                          "--video_log_freq", "-1", "--output_dir", str(tmp_path / "cli"), "--save_params"],
                         capture_output=True, text=True)
    assert cli.returncode == 0, cli.stderr
    cli_dir = next((tmp_path / "cli").iterdir())
    row = (cli_dir / "metrics.csv").read_text().splitlines()[-1].split(",")
    head = (cli_dir / "metrics.csv").read_text().splitlines()[0].split(",")
    assert float(row[head.index("Eval_AverageReturn")]) == metrics["Eval_AverageReturn"]
    policy = mjil.Policy.load(next(logdir.glob("policy_itr_0*.safetensors")))
    assert (policy.obs_dim, policy.act_dim, policy.loss) == (11, 3, "l1")
    assert policy(np.zeros(11)).shape == (3,)
    assert policy.history_len == 1


def test_sac_in_process_gives_the_command_lines_numbers(tmp_path):
    settings = dict(env_name="HalfCheetah-v4", total_timesteps=600, learning_starts=200,
                    eval_freq=300, eval_episodes=1, batch_size=32, hidden_size=16, num_threads=1)
    logdir, metrics = mjil.sac(output_dir=str(tmp_path / "py"), **settings)
    assert logdir.name.startswith("sac_HalfCheetah-v4_")
    # The second evaluation is row 1 (rows count from 0, as run_hw1's iterations).
    assert metrics["itr"] == 1 and metrics["Train_EnvstepsSoFar"] == 600
    assert metrics["qf1_loss"] > 0 and 0 < metrics["alpha"] < 1
    words = [w for k, v in settings.items() for w in (f"--{k}", str(v))]
    cli = subprocess.run([str(BIN / "mjil"), "sac", *words, "--output_dir", str(tmp_path / "cli")],
                         capture_output=True, text=True, env={**os.environ, "RAYON_NUM_THREADS": "1"})
    assert cli.returncode == 0, cli.stderr
    lines = (next((tmp_path / "cli").iterdir()) / "metrics.csv").read_text().splitlines()
    head, row = lines[0].split(","), lines[-1].split(",")
    for name in ("Eval_AverageReturn", "qf1_loss", "actor_loss", "alpha"):
        assert float(row[head.index(name)]) == metrics[name], name
    with pytest.raises(TypeError, match="total_timestep"):
        mjil.sac(env_name="HalfCheetah-v4", total_timestep=10)
    with pytest.raises(ValueError, match="gamma"):
        mjil.sac(env_name="HalfCheetah-v4", gamma=2)



@pytest.mark.parametrize("method", ["iqlearn", "sqil", "dac"])
def test_imitation_in_process_gives_the_command_lines_numbers(tmp_path, method):
    data = tmp_path / "hopper.pkl"
    collect = subprocess.run([str(BIN / "mjil"), "collect", "--expert_policy_file",
                              str(ROOT / "experts" / "Hopper-v4.safetensors"), "--env_name", "Hopper-v4",
                              "--num_trajs", "1", "--output", str(data)], capture_output=True, text=True)
    assert collect.returncode == 0, collect.stderr
    settings = dict(env_name="Hopper-v4", expert_data=str(data), total_timesteps=600,
                    learning_starts=200, eval_freq=300, eval_episodes=1, batch_size=32, hidden_size=16,
                    num_threads=1)
    logdir, metrics = getattr(mjil, method)(output_dir=str(tmp_path / "py"), **settings)
    assert logdir.name.startswith(f"{method}_Hopper-v4_")
    assert metrics["Train_EnvstepsSoFar"] == 600 and metrics["Expert_AverageReturn"] > 3000
    words = [w for k, v in settings.items() for w in (f"--{k}", str(v))]
    cli = subprocess.run([str(BIN / "mjil"), method, *words, "--output_dir", str(tmp_path / "cli")],
                         capture_output=True, text=True, env={**os.environ, "RAYON_NUM_THREADS": "1"})
    assert cli.returncode == 0, cli.stderr
    lines = (next((tmp_path / "cli").iterdir()) / "metrics.csv").read_text().splitlines()
    head, row = lines[0].split(","), lines[-1].split(",")
    for name in ("Eval_AverageReturn", "actor_loss", "alpha"):
        assert float(row[head.index(name)]) == metrics[name], name
    if method == "dac":
        assert float(row[head.index("discriminator_loss")]) == metrics["discriminator_loss"]

def test_run_hw1_takes_the_lab_flags_and_a_history_policy_reads_windows(tmp_path):
    d = need_experts()
    logdir, metrics = mjil.run_hw1(
        expert_policy_file=str(d / "Hopper.pkl"), expert_data=str(d / "expert_data_Hopper-v4.pkl"),
        env_name="Hopper-v4", exp_name="lab", num_agent_train_steps_per_iter=50, eval_batch_size=200,
        ep_len=200, video_log_freq=-1, output_dir=str(tmp_path), save_params=True,
        history_len=3, validation_fraction=0.5, dropout=0.1)
    assert metrics["Validation_Loss"] > 0 and metrics["Training_Loss_Avg100"] > 0
    policy = mjil.Policy.load(next(logdir.glob("policy_itr_0*.safetensors")))
    assert (policy.history_len, policy.obs_dim) == (3, 33)
    assert policy(np.zeros(33)).shape == (3,)
    # An episode's observations so far, through the window rule of training.
    obs = np.arange(4 * 11, dtype=np.float64).reshape(4, 11) / 50
    np.testing.assert_array_equal(policy.act_history(obs[:1]), policy(np.concatenate([obs[0]] * 3)))
    np.testing.assert_array_equal(policy.act_history(obs[:2]), policy(np.concatenate([obs[0], obs[0], obs[1]])))
    np.testing.assert_array_equal(policy.act_history(obs), policy(np.concatenate([obs[1], obs[2], obs[3]])))
    with pytest.raises(ValueError, match="expected"):
        policy.act_history(np.zeros((2, 33)))


def test_run_hw1_flag_errors_are_value_errors(tmp_path):
    with pytest.raises(ValueError, match="n_iter"):
        mjil.run_hw1(["-env", "Hopper-v4", "--n_iter", "many"])
    with pytest.raises(ValueError, match="nope.pkl: no such file"):
        mjil.run_hw1(expert_policy_file=str(tmp_path / "nope.pkl"), expert_data=str(tmp_path / "nope.pkl"),
                     env_name="Hopper-v4", exp_name="x", output_dir=str(tmp_path))
    # A command line as one string is refused, not split into characters.
    for run in (mjil.run_hw1, mjil.sac):
        with pytest.raises(TypeError, match=r"shlex.split\('-env Hopper-v4'\)"):
            run("-env Hopper-v4")
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_stops_run_hw1_with_every_file_valid(tmp_path):
    d = need_experts()
    n_iter = 400

    sent = []

    def interrupt_mid_run():
        # SIGINT to this process, as a Ctrl-C in a terminal or notebook, once the run has
        # logged 3 iterations (the state itself, not a time: machines differ in speed).
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                rows = [len(f.read_text().splitlines()) for f in tmp_path.glob("*/metrics.csv")]
            except OSError:  # the folder or file changed between the glob and the read
                rows = []
            if rows and rows[0] >= 4:
                sent.append(time.monotonic())
                os.kill(os.getpid(), signal.SIGINT)
                return
            time.sleep(0.005)

    # Python's Ctrl-C handler, as an interactive Python has it: a process started in the
    # background by a non-interactive shell inherits SIGINT ignored, and Python then keeps it so.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    watcher = threading.Thread(target=interrupt_mid_run, daemon=True)
    watcher.start()
    started = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            mjil.run_hw1(expert_policy_file=str(d / "Hopper.pkl"), expert_data=str(d / "expert_data_Hopper-v4.pkl"),
                         env_name="Hopper-v4", exp_name="stop", do_dagger=True, n_iter=n_iter, video_log_freq=-1,
                         output_dir=str(tmp_path))
    finally:
        signal.signal(signal.SIGINT, previous)
    watcher.join()
    assert sent, "the run never logged 3 iterations"
    assert time.monotonic() - started < 60
    (logdir,) = list(tmp_path.iterdir())
    lines = (logdir / "metrics.csv").read_text().splitlines()
    # Stopped mid-run (the precondition), with every row whole.
    assert 4 <= len(lines) < n_iter + 1, len(lines)
    assert all(len(l.split(",")) == len(lines[0].split(",")) for l in lines)


def test_bad_single_env_input_raises_named_errors():
    env = mjil.make("Hopper-v4")
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(3))  # gymnasium.make's OrderEnforcing, as for Gymnasium's env
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(4,\).*\(3,\)"):
        env.unwrapped.step(np.zeros(4))
    with pytest.raises(ValueError, match=r"action\[1\] is NaN"):
        env.unwrapped.step(np.array([0.0, np.nan, 0.0]))
    with pytest.raises(TypeError, match="dtype"):
        env.unwrapped.step(np.array(["a", "b", "c"]))
    with pytest.raises(ValueError, match=r"must be in \[0, 2\*\*64\)"):
        env.reset(seed=2**64)
    with pytest.raises(ValueError):
        env.reset(seed=-1)
    with pytest.raises(gym.error.Error, match="python integer"):
        env.reset(seed=1.5)
    with pytest.raises(ValueError, match="qpos has length 2, the model expects 6"):
        env.unwrapped.set_state(np.zeros(2), np.zeros(6))
    with pytest.raises(TypeError, match="unknown option 'ctrl_cost'.*ctrl_cost_weight"):
        mjil.make("Hopper-v4", ctrl_cost=0.1)
    with pytest.raises(ValueError, match="healthy_z_range.*low,high"):
        mjil.make("Hopper-v4", healthy_z_range="tall")
    with pytest.raises(gym.error.Error):
        mjil.make("Pusher-v4")  # Gymnasium's own refuses MuJoCo 3: not an mjil id
    # Terminated: the env steps on without a reset, as Gymnasium's does (its wrappers refuse a
    # step only before the first reset), to the same numbers.
    theirs = gym.make("Hopper-v4")
    for e in (env, theirs):
        e.reset(seed=0)
        e.unwrapped.set_state(np.array([0, 0.3, 0, 0, 0, 0.0]), np.zeros(6))
    for _ in range(3):
        a, b = env.step(np.zeros(3, np.float32)), theirs.step(np.zeros(3, np.float32))
        assert a[2] and b[2] and np.array_equal(a[0], b[0]) and a[1] == b[1]
    env.reset(seed=0)
    assert env.step(np.zeros(3, np.float32))[0].shape == (11,)


def test_a_rust_panic_is_a_python_exception():
    from mjil import _mjil
    with pytest.raises(BaseException, match="deliberate panic") as e:
        _mjil._raise_panic()
    assert type(e.value).__name__ == "PanicException"
    assert mjil.make("Hopper-v4").reset(seed=0)[0].shape == (11,)


def test_the_gil_is_released_while_a_vector_env_steps():
    env = gym.make_vec("mjil/Ant-v4", num_envs=16, vectorization_mode="vector_entry_point")
    env.reset(seed=0)
    ticks = []
    stop = threading.Event()

    def ticker():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.0005)

    t = threading.Thread(target=ticker)
    t.start()
    acts = np.zeros((16, 8))
    t0 = time.perf_counter()
    for _ in range(300):
        env.step(acts)
    elapsed = time.perf_counter() - t0
    stop.set()
    t.join()
    # With the GIL held for the whole loop the ticker would stall; it keeps ticking instead.
    during = [x for x in ticks if t0 < x < t0 + elapsed]
    assert len(during) > 0.2 * elapsed / 0.0005, (len(during), elapsed)


def need_gl() -> str:
    """The GL backend the render tests draw with (skipped, saying so, when none)."""
    if not any(Path(p).exists() for p in ("/usr/lib/x86_64-linux-gnu/libOSMesa.so.8", "/dev/nvidia0")):
        if os.environ.get("MJIL_REQUIRE_GL"):
            pytest.fail("no GL backend (OSMesa or a GPU) and MJIL_REQUIRE_GL is set")
        pytest.skip("no GL backend (OSMesa or a GPU)")
    return "egl" if Path("/dev/nvidia0").exists() else "osmesa"


def gym_frames(tmp_path, env_id, seed, size, actions):
    """Gymnasium's own env, reset with `seed`, rendered in its own process before each action
    (tests/gym_render_frames.py): frame k is the env after k steps."""
    np.savez(tmp_path / "a.npz", a=actions)
    backend = need_gl()
    subprocess.run([sys.executable, str(ROOT / "tests" / "gym_render_frames.py"), env_id, str(seed),
                    str(size[0]), str(size[1]), str(tmp_path / "a.npz"), str(tmp_path / "f.npz")], check=True,
                   env=dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend), cwd=tmp_path)
    return np.load(tmp_path / "f.npz")["frames"]


def test_render_draws_what_gymnasiums_renderer_draws(tmp_path):
    need_gl()
    ours = mjil.make("Hopper-v4", render_mode="rgb_array", width=64, height=48)
    ours.reset(seed=3)
    frame = ours.render()
    ours.close()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.std() > 0
    with pytest.raises(ValueError, match="render size is 1000000x48"):
        big = mjil.make("Hopper-v4", render_mode="rgb_array", width=10**6, height=48)
        big.reset(seed=0)
        big.render()
    assert np.array_equal(gym_frames(tmp_path, "Hopper-v4", 3, (64, 48), np.zeros((1, 3)))[0], frame)


def test_render_after_steps_is_gymnasiums_frame_and_a_copy_draws_the_same(tmp_path):
    import copy
    need_gl()
    actions = np.random.default_rng(0).uniform(-1, 1, (11, 6)).astype(np.float32)
    size = (96, 96)
    ours = gym.make("mjil/HalfCheetah-v4", render_mode="rgb_array", width=size[0], height=size[1])
    ours.reset(seed=3)
    frames = [ours.render()]
    for a in actions[:10]:
        ours.step(a)
        frames.append(ours.render())
    twin = copy.deepcopy(ours.unwrapped)
    assert np.array_equal(twin.render(), frames[-1])
    # The same states drawn from qpos and qvel alone (set_state, then mj_forward): MuJoCo's
    # poses after a step lag its last substep, so these differ from Gymnasium's frames.
    posed = mjil.make("HalfCheetah-v4", render_mode="rgb_array", width=size[0], height=size[1])
    posed.reset(seed=3)
    assert np.array_equal(posed.render(), frames[0])  # its free camera aimed as ours
    posed.unwrapped.set_state(ours.unwrapped.qpos, ours.unwrapped.qvel)
    assert not np.array_equal(posed.render(), frames[-1]), "the test's precondition: a visible lag"
    for env in (ours, twin, posed):
        env.close()
    reference = gym_frames(tmp_path, "HalfCheetah-v4", 3, size, actions)
    for k, (got, want) in enumerate(zip(frames, reference)):
        assert np.array_equal(got, want), f"frame after {k} steps: {np.mean(got != want):.1%} of values differ"


def test_the_type_stubs_name_what_the_extension_exports():
    import ast
    from mjil import _mjil
    stub = ast.parse((Path(mjil.__file__).parent / "_mjil.pyi").read_text())
    declared = {n.name for n in stub.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    declared |= {n.target.id for n in stub.body if isinstance(n, ast.AnnAssign)}
    exported = {n for n in dir(_mjil) if not n.startswith("__")} | {"__version__"}
    assert declared == exported
    for cls in ("Env", "VecEnv", "Expert", "Policy"):
        node = next(n for n in stub.body if isinstance(n, ast.ClassDef) and n.name == cls)
        methods = {f.name for f in node.body if isinstance(f, ast.FunctionDef)} - {"__init__"}
        assert methods == {m for m in dir(getattr(_mjil, cls)) if not m.startswith("_")}, cls


def test_run_hw1_reports_each_iteration_and_a_raising_callback_stops_it(tmp_path):
    d = need_experts()
    flags = dict(expert_policy_file=str(d / "Hopper.pkl"), expert_data=str(d / "expert_data_Hopper-v4.pkl"),
                 env_name="Hopper-v4", exp_name="cb", do_dagger=True, n_iter=4, ep_len=200,
                 batch_size=400, eval_batch_size=400, num_agent_train_steps_per_iter=50,
                 video_log_freq=-1)
    seen = []
    logdir, metrics = mjil.run_hw1(output_dir=str(tmp_path / "all"), on_iteration=lambda i, m: seen.append((i, m)),
                                   **flags)
    assert [i for i, _ in seen] == [0, 1, 2, 3]
    rows = (logdir / "metrics.csv").read_text().splitlines()
    head = rows[0].split(",")
    for (i, m), row in zip(seen, rows[1:]):
        cells = row.split(",")
        assert m["itr"] == i
        assert m["Eval_AverageReturn"] == float(cells[head.index("Eval_AverageReturn")])

    class Enough(Exception):
        pass

    def stop_after_two(i, m):
        if i == 1:
            raise Enough("two are enough")

    with pytest.raises(Enough, match="two are enough"):
        mjil.run_hw1(output_dir=str(tmp_path / "cut"), on_iteration=stop_after_two, **flags)
    (cut,) = list((tmp_path / "cut").iterdir())
    assert len((cut / "metrics.csv").read_text().splitlines()) == 3, "header, iterations 0 and 1"
