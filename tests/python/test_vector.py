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


@pytest.mark.parametrize("env_id", ["Hopper-v4", "Walker2d-v5", "Ant-v5", "HalfCheetah-v4"])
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
