"""mjil's vector env against Gymnasium's own `SyncVectorEnv` of Gymnasium's envs (gymnasium
1.4.0): every returned array and info, in both autoreset modes, for several thread counts."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from gymnasium.utils.env_checker import data_equivalence


def make_pair(env_id, n, mode, threads=2, **kwargs):
    ours = gym.make_vec("mjil/" + env_id, num_envs=n, vectorization_mode="vector_entry_point",
                        num_threads=threads, autoreset_mode=mode, max_episode_steps=kwargs.pop("steps", 1000), **kwargs)
    theirs = SyncVectorEnv([lambda: gym.make(env_id, max_episode_steps=ours.spec.kwargs["max_episode_steps"], **kwargs)
                            for _ in range(n)], autoreset_mode=mode)
    return ours, theirs


def assert_same(a, b, what):
    assert data_equivalence(a, b, exact=True), f"{what}: gymnasium {a!r}\nmjil {b!r}"


@pytest.mark.parametrize("env_id", ["Hopper-v4", "Walker2d-v5", "Ant-v5", "HalfCheetah-v4", "Humanoid-v5"])
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_env_equals_sync_vector_env(env_id, mode):
    # A short TimeLimit and falling Hoppers make both truncation and termination happen.
    ours, theirs = make_pair(env_id, 5, mode, steps=60)
    assert ours.metadata["autoreset_mode"] == mode
    assert ours.single_observation_space == theirs.single_observation_space
    assert ours.observation_space == theirs.observation_space
    assert ours.action_space == theirs.action_space
    oa, ia = theirs.reset(seed=11)
    ob, ib = ours.reset(seed=11)
    assert_same(oa, ob, "reset obs")
    assert_same(ia, ib, "reset info")
    rng = np.random.default_rng(0)
    ends = 0
    for t in range(200):
        act = rng.uniform(-1, 1, theirs.action_space.shape).astype(np.float32)
        ra, rb = theirs.step(act), ours.step(act)
        for what, x, y in zip(["obs", "reward", "terminated", "truncated", "info"], ra, rb):
            assert_same(x, y, f"step {t} {what}")
        ends += int(np.sum(ra[2] | ra[3]))
    assert ends > 5


def test_disabled_autoreset_is_sync_vector_envs_with_the_user_resetting_ended_envs():
    ours, theirs = make_pair("Hopper-v4", 4, AutoresetMode.DISABLED, steps=40)
    assert ours.metadata["autoreset_mode"] == AutoresetMode.DISABLED
    assert_same(theirs.reset(seed=3), ours.reset(seed=3), "reset")
    rng = np.random.default_rng(2)
    resets = 0
    for t in range(150):
        act = rng.uniform(-1, 1, theirs.action_space.shape).astype(np.float32)
        ra, rb = theirs.step(act), ours.step(act)
        assert_same(ra, rb, f"step {t}")
        ended = ra[2] | ra[3]
        if ended.any():
            resets += 1
            assert_same(theirs.reset(options={"reset_mask": ended}), ours.reset(options={"reset_mask": ended}),
                        f"masked reset after step {t}")
    assert resets > 3
    # Stepping an env that ended without resetting it: SyncVectorEnv asserts; mjil says what
    # to do, and steps no env.
    zero = np.zeros(ours.action_space.shape, np.float32)
    while True:
        _, _, terminated, truncated, _ = ours.step(zero)
        if (terminated | truncated).any():
            break
    before = ours.call("state_vector")
    with pytest.raises(ValueError, match=r"env \d ended at the last step: reset it first"):
        ours.step(zero)
    assert all(np.array_equal(a, b) for a, b in zip(before, ours.call("state_vector")))


def test_reset_with_a_list_of_seeds_and_a_reset_mask():
    ours, theirs = make_pair("Hopper-v5", 3, AutoresetMode.NEXT_STEP)
    for env in (ours, theirs):
        env.reset(seed=[4, 5, 9])
    for _ in range(5):
        act = np.full((3, 3), 0.3, np.float32)
        assert_same(theirs.step(act), ours.step(act), "step")
    mask = np.array([False, True, False])
    oa, ia = theirs.reset(seed=[None, 2, None], options={"reset_mask": mask})
    ob, ib = ours.reset(seed=[None, 2, None], options={"reset_mask": mask})
    assert_same(oa, ob, "masked reset obs")
    assert_same(ia, ib, "masked reset info")


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_results_do_not_depend_on_the_thread_count(threads):
    ref, _ = make_pair("Ant-v4", 7, AutoresetMode.NEXT_STEP, threads=1)
    env, _ = make_pair("Ant-v4", 7, AutoresetMode.NEXT_STEP, threads=threads)
    assert np.array_equal(ref.reset(seed=3)[0], env.reset(seed=3)[0])
    rng = np.random.default_rng(1)
    for _ in range(50):
        act = rng.uniform(-1, 1, (7, 8))
        a, b = ref.step(act), env.step(act)
        assert all(np.array_equal(x, y) for x, y in zip(a[:4], b[:4]))


def test_results_are_written_in_place_and_copied_unless_asked():
    env = gym.make_vec("mjil/Hopper-v4", num_envs=4, vectorization_mode="vector_entry_point")
    o1, _ = env.reset(seed=0)
    o2 = env.step(np.zeros((4, 3)))[0]
    assert not np.shares_memory(o1, o2) and not np.array_equal(o1, o2)
    raw = gym.make_vec("mjil/Hopper-v4", num_envs=4, vectorization_mode="vector_entry_point", copy=False)
    r1, _ = raw.reset(seed=0)
    r2 = raw.step(np.zeros((4, 3)))[0]
    assert r1 is r2  # the array the Rust env writes into
    assert np.array_equal(r2, o2)


def test_bad_vector_input_raises_named_errors():
    env = gym.make_vec("mjil/Hopper-v4", num_envs=2, vectorization_mode="vector_entry_point")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2, 2\).*\(2, 3\)"):
        env.step(np.zeros((2, 2)))
    bad = np.zeros((2, 3))
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match="env 1, action 2.*NaN"):
        env.step(bad)
    with pytest.raises(TypeError, match="dtype"):
        env.step(np.zeros((2, 3), dtype=np.complex128))
    with pytest.raises(ValueError, match="length must match num_envs=2"):
        env.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match=r"seed\[1\] must be in \[0, 2\*\*64\)"):
        env.reset(seed=[1, -5])
    with pytest.raises(ValueError, match="num_envs is 1000000000000.*MiB available"):
        gym.make_vec("mjil/Hopper-v4", num_envs=10**12, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="num_threads"):
        gym.make_vec("mjil/Hopper-v4", num_envs=2, vectorization_mode="vector_entry_point", num_threads=0)
    with pytest.raises(TypeError, match="unknown option 'ctrl_cost'.*ctrl_cost_weight"):
        gym.make_vec("mjil/Hopper-v4", num_envs=2, vectorization_mode="vector_entry_point", ctrl_cost=1.0)
    # After the errors the env still steps.
    assert env.step(np.zeros((2, 3)))[0].shape == (2, 11)


def test_step_before_reset_raises_as_gymnasiums_vector_envs_do():
    theirs = SyncVectorEnv([lambda: gym.make("Hopper-v4") for _ in range(2)])
    with pytest.raises(gym.error.ResetNeeded):
        theirs.step(np.zeros((2, 3)))
    ours = gym.make_vec("mjil/Hopper-v4", num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(gym.error.ResetNeeded, match="before calling env.reset"):
        ours.step(np.zeros((2, 3)))
    # A reset of one env leaves the other un-reset: still refused.
    ours.reset(seed=0, options={"reset_mask": np.array([True, False])})
    with pytest.raises(gym.error.ResetNeeded, match="env 1"):
        ours.step(np.zeros((2, 3)))
    ours.reset(seed=0)
    assert ours.step(np.zeros((2, 3)))[0].shape == (2, 11)


def test_the_arrays_lent_with_copy_false_cannot_be_made_writeable():
    raw = gym.make_vec("mjil/Hopper-v4", num_envs=3, vectorization_mode="vector_entry_point", copy=False)
    obs, _ = raw.reset(seed=0)
    for a in raw.unwrapped._venv.arrays():
        assert not a.flags.writeable and not a.flags.owndata
        with pytest.raises(ValueError, match="WRITEABLE"):
            a.flags.writeable = True
        # Nor through what the array is a view of.
        with pytest.raises((ValueError, AttributeError)):
            a.base.flags.writeable = True
    with pytest.raises(ValueError, match="read-only"):
        obs[0, 0] = 1.0


def test_num_threads_defaults_to_every_core_as_the_command_line():
    import os
    env = gym.make_vec("mjil/Hopper-v4", num_envs=3, vectorization_mode="vector_entry_point")
    assert env.unwrapped.num_threads == len(os.sched_getaffinity(0))
    assert gym.make_vec("mjil/Hopper-v4", num_envs=3, vectorization_mode="vector_entry_point",
                        num_threads=1).unwrapped.num_threads == 1


def test_info_dtypes_follow_the_env_for_the_single_and_the_vector_env():
    # use_contact_forces=1 (an int, as Gymnasium takes it): reward_ctrl holds the float64
    # contact cost, in the single env as in the vector env (one rule, in Rust).
    single = gym.make("mjil/Ant-v4", use_contact_forces=1)
    single.reset(seed=0)
    _, _, _, _, info = single.step(np.zeros(8, np.float32))
    theirs = gym.make("Ant-v4", use_contact_forces=1)
    theirs.reset(seed=0)
    assert type(info["reward_ctrl"]) is type(theirs.step(np.zeros(8, np.float32))[4]["reward_ctrl"])
    ours, sync = make_pair("Ant-v4", 2, AutoresetMode.NEXT_STEP, use_contact_forces=1)
    ours.reset(seed=0)
    sync.reset(seed=0)
    a = np.zeros((2, 8), np.float32)
    assert_same(sync.step(a)[4], ours.step(a)[4], "infos")


def test_the_seed_rule_is_one_for_the_single_and_the_vector_env():
    env = gym.make_vec("mjil/Hopper-v4", num_envs=2, vectorization_mode="vector_entry_point")
    # seed + i past 2^64 for env 1 is refused, as 2^64 is for one env; 2^64 - 2 works.
    with pytest.raises(ValueError, match=r"must be in \[0, 2\*\*64\), got 18446744073709551615 \+ 1"):
        env.reset(seed=2**64 - 1)
    with pytest.raises(ValueError, match=r"must be in \[0, 2\*\*64\)"):
        gym.make("mjil/Hopper-v4").reset(seed=2**64)
    obs, _ = env.reset(seed=2**64 - 2)
    lone = gym.make("mjil/Hopper-v4")
    assert np.array_equal(obs[1], lone.reset(seed=2**64 - 1)[0])
    with pytest.raises(gym.error.Error, match="python integer"):
        env.reset(seed=True)


def test_call_get_attr_and_set_attr_as_sync_vector_envs():
    ours = gym.make_vec("mjil/Hopper-v4", num_envs=3, vectorization_mode="vector_entry_point",
                        ctrl_cost_weight=0.2)
    theirs = gym.vector.SyncVectorEnv([lambda: gym.make("Hopper-v4", ctrl_cost_weight=0.2) for _ in range(3)])
    for name in ("_ctrl_cost_weight", "_healthy_z_range", "_reset_noise_scale", "frame_skip", "dt",
                 "observation_space", "action_space", "render_mode"):
        assert ours.get_attr(name) == theirs.get_attr(name), name
    for a, b in zip(ours.call("init_qpos"), theirs.call("init_qpos")):
        assert np.array_equal(a, b)
    ours.set_attr("tag", [1, 2, 3])
    theirs.set_attr("tag", [1, 2, 3])
    assert ours.get_attr("tag") == theirs.get_attr("tag") == (1, 2, 3)
    ours.set_attr("tag", 7)
    assert ours.call("tag") == (7, 7, 7)
    ours.set_attr("scale", lambda k: 2 * k)
    assert ours.call("scale", 4) == (8, 8, 8)
    with pytest.raises(AttributeError, match="_ctrl_cost_weight is fixed when the envs are made"):
        ours.set_attr("_ctrl_cost_weight", 1.0)
    with pytest.raises(AttributeError, match="no attribute 'np_random_of_mine'"):
        ours.call("np_random_of_mine")
    with pytest.raises(ValueError, match="Got `2` values for 3 environments"):
        ours.set_attr("tag", [1, 2])
    # Each env's live state, and mujoco's model and data over it, as SyncVectorEnv's envs
    # give them: the same edit of env 1's masses gives the same steps.
    ours.reset(seed=5)
    theirs.reset(seed=5)
    for u in (ours.get_attr("unwrapped")[1], theirs.envs[1].unwrapped):
        u.model.body_mass[1:] *= 1.5
    rng = np.random.default_rng(1)
    for _ in range(30):
        a = rng.uniform(-1, 1, (3, 3)).astype(np.float32)
        assert np.array_equal(ours.step(a)[0], theirs.step(a)[0])
    for a, b in zip(ours.call("state_vector"), theirs.call("state_vector")):
        assert np.array_equal(a, b)
    for a, b, q in zip(ours.get_attr("data"), theirs.get_attr("data"), ours.get_attr("qpos")):
        assert np.array_equal(a.xpos, b.xpos) and np.array_equal(q, b.qpos)
    with pytest.raises(AttributeError, match="qpos is fixed when the envs are made"):
        ours.set_attr("qpos", 0)
    ours.close()
    theirs.close()


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_a_pickled_or_copied_vector_env_continues_the_same_trajectories(mode):
    import copy
    import pickle

    ours = gym.make_vec("mjil/Hopper-v4", num_envs=3, vectorization_mode="vector_entry_point",
                        autoreset_mode=mode, max_episode_steps=25, ctrl_cost_weight=0.2)
    ours.reset(seed=4)
    rng = np.random.default_rng(5)
    acts = rng.uniform(-1, 1, (80,) + ours.action_space.shape).astype(np.float32)
    # Cut where an env has just ended (under NEXT_STEP its reset is pending), the others
    # mid-episode.
    cut = next(k + 1 for k, a in enumerate(acts) if np.any(ours.step(a)[2:4]))
    assert cut < 60
    ours.set_attr("tag", [1, 2, 3])
    copies = [pickle.loads(pickle.dumps(ours)), copy.deepcopy(ours)]
    for c in copies:
        assert c.get_attr("tag") == (1, 2, 3) and c.get_attr("_ctrl_cost_weight") == (0.2,) * 3
        assert c.spec == ours.spec and c.autoreset_mode == mode
    for t, a in enumerate(acts[cut:]):
        want = ours.step(a)
        for c in copies:
            assert_same(want, c.step(a), f"step {cut + t}")
