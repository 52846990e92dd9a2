"""mjil's envs seen through Gymnasium's own tools: `check_env` and `check_environments_match`
against Gymnasium's MuJoCo envs (gymnasium 1.4.0, mujoco 3.17.0, as pinned in requirements.txt)."""

import inspect
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.utils.env_match import check_environments_match
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import SyncVectorEnv

import mjil
from conftest import ENV_IDS


def warnings_of(make):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = make()
        check_env(env.unwrapped, skip_render_check=True)
        env.close()
    return sorted({str(w.message) for w in caught if "out of date" not in str(w.message)})


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_check_env_passes_with_no_warning_beyond_gymnasiums_own(env_id):
    ours = warnings_of(lambda: gym.make("mjil/" + env_id))
    theirs = warnings_of(lambda: gym.make(env_id))
    extra = [w for w in ours if w not in theirs]
    assert extra == [], f"warnings Gymnasium's own {env_id} does not give: {extra}"


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_matches_gymnasium_over_1000_steps(env_id):
    for seed in (0, 7):
        a, b = gym.make(env_id), gym.make("mjil/" + env_id)
        # data_equivalence: same types and exactly equal values for rewards and infos.
        check_environments_match(a, b, num_steps=1000, seed=seed, skip_render=True)


@pytest.mark.parametrize("env_id", ["Hopper-v4", "Ant-v5"])
def test_float64_actions_and_kwargs_match_gymnasium(env_id):
    kwargs = {"ctrl_cost_weight": 0.3, "reset_noise_scale": 0.02}
    a, b = gym.make(env_id, **kwargs), gym.make("mjil/" + env_id, **kwargs)
    rng = np.random.default_rng(3)
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    assert np.array_equal(oa, ob)
    for _ in range(300):
        act = rng.uniform(-1.5, 1.5, a.action_space.shape)  # float64, beyond the bounds
        ra, rb = a.step(act), b.step(act)
        assert np.array_equal(ra[0], rb[0]) and ra[1] == rb[1] and ra[2:4] == rb[2:4]
        assert {k: (type(v), v) for k, v in ra[4].items()} == {k: (type(v), v) for k, v in rb[4].items()}
        if ra[2] or ra[3]:
            a.reset(seed=1)
            b.reset(seed=1)


def test_spaces_spec_and_unwrapped_are_gymnasiums():
    for env_id in ENV_IDS:
        a, b = gym.make(env_id), mjil.make(env_id)
        assert a.observation_space == b.observation_space, env_id
        assert a.action_space == b.action_space, env_id
        assert b.spec.id == "mjil/" + env_id
        assert b.spec.max_episode_steps == a.spec.max_episode_steps, env_id
        assert isinstance(b.unwrapped, mjil.MjilEnv)
        assert b.unwrapped.dt == a.unwrapped.dt
        assert b.metadata["render_fps"] == a.metadata["render_fps"]


def test_set_state_matches_gymnasium():
    a, b = gym.make("Walker2d-v4"), mjil.make("Walker2d-v4")
    a.reset(seed=0)
    b.reset(seed=0)
    qpos = a.unwrapped.init_qpos + 0.05
    qvel = a.unwrapped.init_qvel - 0.3
    a.unwrapped.set_state(qpos, qvel)
    b.unwrapped.set_state(qpos, qvel)
    act = np.full(6, 0.25, np.float32)
    ra, rb = a.step(act), b.step(act)
    assert np.array_equal(ra[0], rb[0]) and ra[1] == rb[1]
    assert np.array_equal(b.unwrapped.qpos, a.unwrapped.data.qpos)


def test_time_limit_truncates_at_max_episode_steps():
    env = mjil.make("HalfCheetah-v4", max_episode_steps=5)
    env.reset(seed=0)
    flags = [env.step(env.action_space.sample())[3] for _ in range(5)]
    assert flags == [False] * 4 + [True]


@pytest.mark.parametrize("env_id, kwargs", [
    ("Ant-v4", {"use_contact_forces": True}),  # reward_ctrl then holds the float64 contact cost
    ("Ant-v5", {"include_cfrc_ext_in_observation": False, "contact_cost_weight": 1e-3}),
    ("Hopper-v5", {"terminate_when_unhealthy": False, "healthy_z_range": (0.5, 3.0)}),
    ("Walker2d-v5", {"frame_skip": 2, "forward_reward_weight": 2.0}),
    ("HalfCheetah-v4", {"exclude_current_positions_from_observation": False}),
    ("InvertedPendulum-v5", {"reset_noise_scale": 0.05}),  # int rewards, batched as int64
    ("InvertedDoublePendulum-v5", {"healthy_reward": 5.0, "frame_skip": 3}),
    ("Swimmer-v5", {"exclude_current_positions_from_observation": False, "ctrl_cost_weight": 0.01}),
    ("Reacher-v5", {"reward_dist_weight": 2.0, "reward_control_weight": 0.5}),
    ("Pusher-v5", {"reward_near_weight": 1.0, "reward_control_weight": 0.2}),
])
def test_constructor_arguments_match_gymnasium(env_id, kwargs):
    a, b = gym.make(env_id, **kwargs), gym.make("mjil/" + env_id, **kwargs)
    check_environments_match(a, b, num_steps=300, seed=2, skip_render=True)
    va = SyncVectorEnv([lambda: gym.make(env_id, **kwargs)] * 2)
    vb = gym.make_vec("mjil/" + env_id, num_envs=2, vectorization_mode="vector_entry_point", **kwargs)
    assert data_equivalence(va.reset(seed=1), vb.reset(seed=1), exact=True)
    act = np.full((2,) + a.action_space.shape, 0.5, np.float32)
    for _ in range(20):
        assert data_equivalence(va.step(act), vb.step(act), exact=True)


def other_openblas_kernels():
    """Of the two kernels that round differently, those this CPU executes but does not pick
    (its own is what the other tests here run under)."""
    flags = open("/proc/cpuinfo").read()
    runs = ["Haswell"] + (["SkylakeX"] if " avx512vl" in flags else [])
    own = mjil._mjil.openblas_kernel()
    others = [k for k in runs if k != own]
    # On a CPU without AVX-512 there is no other kernel to run: a skip that says so.
    return others or [pytest.param(None, marks=pytest.mark.skip(
        reason=f"this CPU runs no kernel of Haswell and SkylakeX but its own ({own})"))]


@pytest.mark.parametrize("coretype", other_openblas_kernels())
def test_matches_gymnasium_under_each_openblas_kernel(coretype):
    # numpy's OpenBLAS picks its kernel once, at load, from OPENBLAS_CORETYPE (or cpuid), and
    # the AVX-512 kernel fuses multiply-adds (Ant's distance_from_origin is a BLAS norm): a fresh
    # process per kernel, mjil reading the same variable. One seed: the default kernel's test
    # runs both; this one is about the kernel.
    import os
    import subprocess
    import sys
    code = ("import warnings, gymnasium as gym, mjil; warnings.filterwarnings('ignore'); "
            "from gymnasium.utils.env_match import check_environments_match; "
            "import sys; sys.path.insert(0, sys.argv[1]); from numpy_dot import corename; "
            "print(corename(), mjil._mjil.openblas_kernel()); "
            "[check_environments_match(gym.make(i), gym.make('mjil/' + i), num_steps=1000, seed=s, skip_render=True) "
            "for i in mjil._mjil.ENV_IDS for s in (7,)]; print('matched')")
    from conftest import ROOT
    out = subprocess.run([sys.executable, "-c", code, str(ROOT / "tests")], capture_output=True, text=True,
                         env=dict(os.environ, OPENBLAS_CORETYPE=coretype), timeout=600)
    assert out.returncode == 0, out.stderr
    numpy_kernel, mjil_kernel, matched = out.stdout.split()
    assert numpy_kernel == mjil_kernel == coretype and matched == "matched", out.stdout


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_declared_facts_are_gymnasiums(env_id):
    from mjil import _mjil
    facts = _mjil.env_facts(env_id)
    assert facts["id"] == env_id
    assert facts["max_episode_steps"] == gym.spec(env_id).max_episode_steps
    assert gym.spec("mjil/" + env_id).max_episode_steps == facts["max_episode_steps"]
    theirs = gym.make(env_id)
    theirs.reset(seed=0)
    _, reward, _, _, info = theirs.step(np.zeros(theirs.action_space.shape, np.float32))
    # The declared info keys in order, each of the declared type under a float32 action, and
    # the reward's type.
    python_type = {"float64": np.float64, "action": np.float32, "float": float, "int": int, "array": np.ndarray}
    assert [(k, type(v)) for k, v in info.items()] == \
        [(k, python_type[kind]) for k, kind in facts["info"].items()]
    assert type(reward) is python_type[facts["reward"]]
    assert theirs.unwrapped.fullpath.endswith("/" + facts["xml_file"])
    # The options are Gymnasium's constructor arguments; the excluded positions its qpos[k:].
    args = inspect.signature(type(theirs.unwrapped).__init__).parameters
    assert set(facts["options"]) <= set(args)
    obs, qpos, qvel = theirs.unwrapped._get_obs(), theirs.unwrapped.data.qpos, theirs.unwrapped.data.qvel
    k = facts["excluded_positions"]
    state = np.concatenate([qpos[k:], qvel])
    assert np.array_equal(obs[:len(state)], state) == (facts["obs_layout"] == "state")
    assert facts["obs_layout"] == "state" or k == 0


@pytest.mark.parametrize("env_id", ["HalfCheetah-v4", "Ant-v5", "Swimmer-v4"])
def test_a_deepcopy_or_pickle_of_a_stepped_env_continues_identically(env_id):
    import copy
    import pickle

    env = gym.make("mjil/" + env_id)
    env.reset(seed=5)
    env.action_space.seed(1)
    for _ in range(10):
        env.step(env.action_space.sample())
    copies = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
    actions = [env.action_space.sample() for _ in range(30)]
    # The original, then each copy, over the same actions and the reset after them (the
    # reset-noise generator carries on; so does the TimeLimit's count).
    runs = []
    for e in [env] + copies:
        steps = [e.step(a) for a in actions]
        runs.append((steps, e.reset(), e.unwrapped._env.elapsed_steps()))
    for other in runs[1:]:
        assert data_equivalence(runs[0], other, exact=True)
    # A stepped copy leaves the original where it was.
    c = copy.deepcopy(env)
    c.step(actions[0])
    assert env.unwrapped._env.elapsed_steps() == 0 and c.unwrapped._env.elapsed_steps() == 1


def test_the_unwrapped_env_steps_before_a_reset_as_gymnasiums_and_so_does_a_copy():
    import copy

    env = mjil.MjilEnv("Hopper-v4")
    theirs = gym.make("Hopper-v4").unwrapped
    c = copy.deepcopy(env)
    action = np.array([0.1, -0.2, 0.3], np.float32)
    want = theirs.step(action)
    for e in (env, c):
        got = e.step(action)
        assert np.array_equal(got[0], want[0]) and got[1] == want[1]
    with pytest.raises(ValueError, match="not a saved mjil env state"):
        env._env.load_state("{")


@pytest.mark.parametrize("env_id, kwargs", [("Hopper-v5", {"ctrl_cost_weight": 0.01}),
                                            ("Ant-v4", {}), ("Humanoid-v4", {"healthy_z_range": (0.9, 2.1)})])
def test_gymnasiums_attributes_are_there_and_equal(env_id, kwargs):
    theirs, ours = gym.make(env_id, **kwargs).unwrapped, gym.make("mjil/" + env_id, **kwargs).unwrapped
    assert np.array_equal(ours.init_qpos, theirs.init_qpos) and np.array_equal(ours.init_qvel, theirs.init_qvel)
    names = [n for n in vars(theirs) if n.startswith("_") and not n.startswith("_ezpickle")
             and isinstance(getattr(theirs, n), (bool, int, float, tuple))]
    assert names, "Gymnasium keeps its constructor arguments"
    for n in names:
        assert getattr(ours, n) == getattr(theirs, n), n
    assert (ours.frame_skip, ours.dt) == (theirs.frame_skip, theirs.dt)
    with pytest.raises(AttributeError, match="fixed when the env is made"):
        ours._ctrl_cost_weight = 0.5


@pytest.mark.parametrize("env_id", ["Hopper-v4", "Humanoid-v5"])
def test_an_edit_of_init_qpos_counts_from_the_next_reset_as_in_gymnasium(env_id):
    theirs, ours = gym.make(env_id).unwrapped, gym.make("mjil/" + env_id).unwrapped
    for env in (theirs, ours):
        env.init_qpos[1] += 0.5  # in place
        env.init_qvel = env.init_qvel + 0.25  # a new array
    for seed in (3, None):
        a, b = theirs.reset(seed=seed)[0], ours.reset(seed=seed)[0]
        assert np.array_equal(a, b), seed
        assert np.array_equal(theirs.data.qpos, ours.qpos)
    for _ in range(5):
        action = theirs.action_space.sample()
        assert np.array_equal(theirs.step(action)[0], ours.step(action)[0])
    # What Gymnasium refuses or takes, the same: dt has no setter; frame_skip, which the Rust
    # env steps, is refused with what to do instead of being taken and ignored.
    with pytest.raises(AttributeError):
        theirs.dt = 0.5
    with pytest.raises(AttributeError):
        ours.dt = 0.5
    with pytest.raises(AttributeError, match="frame_skip=8 to gymnasium.make"):
        ours.frame_skip = 8


@pytest.mark.parametrize("env_id, kwargs", [("Hopper-v4", {}), ("Hopper-v5", {}), ("Walker2d-v5", {}),
                                            ("Ant-v4", {"healthy_z_range": (0.3, 0.6)}),
                                            ("Ant-v5", {"healthy_z_range": (0.3, 0.6)}), ("Humanoid-v4", {})])
def test_is_healthy_and_healthy_reward_are_gymnasiums_step_by_step(env_id, kwargs):
    # Unhealthy states do not end the episode, so both sides pass through them (Ant's narrow
    # range makes its start, at 0.75, unhealthy).
    theirs = gym.make(env_id, terminate_when_unhealthy=False, **kwargs).unwrapped
    ours = gym.make("mjil/" + env_id, terminate_when_unhealthy=False, **kwargs).unwrapped
    theirs.reset(seed=5)
    ours.reset(seed=5)
    rng = np.random.default_rng(5)
    seen = set()
    for _ in range(150):
        assert (ours.is_healthy, ours.healthy_reward) == (theirs.is_healthy, theirs.healthy_reward)
        seen.add(bool(theirs.is_healthy))
        a = rng.uniform(-1, 1, theirs.action_space.shape).astype(np.float32)
        theirs.step(a)
        ours.step(a)
    assert seen == {True, False}, f"only {seen} states seen"
    assert not hasattr(gym.make("mjil/HalfCheetah-v4").unwrapped, "is_healthy")


@pytest.mark.parametrize("env_id", ["Hopper-v4", "HalfCheetah-v5", "Ant-v5"])
def test_unwrapped_model_and_data_are_mujocos_own_over_the_state_the_rust_env_steps(env_id):
    """Domain randomisation as Gymnasium users do it: `unwrapped.model`/`.data` are mujoco's
    `MjModel`/`MjData` over the Rust env's memory, so the same edits give the same steps."""
    import copy
    import pickle

    import mujoco

    theirs, ours = gym.make(env_id).unwrapped, gym.make("mjil/" + env_id).unwrapped
    assert isinstance(ours.model, mujoco.MjModel) and isinstance(ours.data, mujoco.MjData)
    assert ours.model is ours.model and ours.data is ours.data
    for env in (theirs, ours):
        env.model.body_mass[1:] *= 1.3
        env.model.geom_friction[:, 0] *= 0.7
    assert np.array_equal(theirs.reset(seed=3)[0], ours.reset(seed=3)[0])
    rng = np.random.default_rng(0)
    for t in range(150):
        action = rng.uniform(-1, 1, theirs.action_space.shape).astype(np.float32)
        a, b = theirs.step(action), ours.step(action)
        assert np.array_equal(a[0], b[0]) and a[1] == b[1], t
        # Reads see the live state, contact forces included (Gymnasium computes them each step).
        for field in ("qpos", "xpos", "cfrc_ext"):
            assert np.array_equal(getattr(theirs.data, field), getattr(ours.data, field)), (field, t)
    # A write into data counts from the next step; do_simulation steps the shared state.
    zero = np.zeros(theirs.action_space.shape, np.float32)
    for env in (theirs, ours):
        env.data.qvel[0] += 1.0
    assert np.array_equal(theirs.step(zero)[0], ours.step(zero)[0])
    for env in (theirs, ours):
        env.do_simulation(np.ones(theirs.action_space.shape), 4)
    assert np.array_equal(theirs.data.qpos, ours.data.qpos)
    with pytest.raises(ValueError, match="Action dimension mismatch"):
        ours.do_simulation(np.ones(1), 1)
    # A copy keeps the edited model, as Gymnasium's (which pickles its MjModel) does.
    copies = [copy.deepcopy(ours), pickle.loads(pickle.dumps(ours))]
    for c in copies:
        assert np.array_equal(c.model.body_mass, theirs.model.body_mass)
    steps = [e.step(zero)[0] for e in [theirs, ours, *copies]]
    assert all(np.array_equal(steps[0], s) for s in steps[1:])
    # The objects outlive the env that made them.
    model, data = ours.model, ours.data
    del ours, copies
    import gc

    gc.collect()
    assert model.nq == theirs.model.nq and np.array_equal(data.qpos, theirs.data.qpos)


def test_a_numpy_number_as_an_argument_counts_by_its_value_as_in_gymnasium():
    """np.float32(0.1) is 0.10000000149011612 to Gymnasium's env, not the text "0.1": mjil
    reads numbers by value, as its trainer's settings are read."""
    rewards = {}
    for v in (np.float32(0.1), 0.1):
        a, b = gym.make("Hopper-v5", forward_reward_weight=v), gym.make("mjil/Hopper-v5", forward_reward_weight=v)
        a.reset(seed=1)
        b.reset(seed=1)
        act = np.array([0.3, -0.2, 0.9], np.float32)
        for _ in range(3):
            ra, rb = a.step(act), b.step(act)
            assert ra[1] == rb[1] and ra[4] == rb[4], repr(v)
        rewards[type(v)] = ra[1]
    assert rewards[np.float32] != rewards[float], "the test's precondition: the two values differ"
