"""Registers mjil's envs with Gymnasium as ``mjil/<id>`` (``import mjil`` does it)."""

from __future__ import annotations

import gymnasium as gym

from . import _mjil


def register_envs() -> None:
    for env_id in _mjil.ENV_IDS:
        name = "mjil/" + env_id
        if name in gym.registry:
            continue
        gym.register(
            id=name,
            entry_point="mjil._env:MjilEnv",
            vector_entry_point="mjil._vector:MjilVectorEnv",
            # Gymnasium's registered limit for the env, as the Rust env declares it (a
            # TimeLimit wrapper, as for gymnasium.make("Hopper-v4")).
            max_episode_steps=_mjil.env_facts(env_id)["max_episode_steps"],
            kwargs={"env_id": env_id},
        )
