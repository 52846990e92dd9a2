"""Reference side of the env parity tests: replays episodes in Gymnasium's own envs.

Usage: python tests/gym_replay.py ENV_ID MAX_EPISODE_STEPS IN.npz OUT.npz [ENV_ID ...]
(one group of four a replay: one process replays every id the test asks for, since starting
Python and importing Gymnasium costs more than the replay). IN holds, for each episode i,
`ep{i}_qpos`, `ep{i}_qvel` (the start state) and `ep{i}_actions` ([T, act_dim] float64).
Each episode: gymnasium.make(env_id, max_episode_steps=...), reset(seed=0), set_state to the
start state, then step the actions until terminated or truncated. OUT holds, per episode,
`ep{i}_obs` ([n+1, obs_dim], first row the start observation), `ep{i}_reward`,
`ep{i}_terminated`, `ep{i}_truncated` and `ep{i}_info_<key>` for every info key (an array's values
in order, step after step); OUT.keys lists the info keys of
each episode, comma-separated, one line per episode, in Gymnasium's order; OUT.corename the
OpenBLAS kernel numpy loaded (OPENBLAS_CORETYPE as set, or this CPU's).
"""
import sys

import gymnasium as gym
import numpy as np

from numpy_dot import corename


def main(env_id, steps, inp, out):
    spec = np.load(inp, allow_pickle=False)
    env = gym.make(env_id, max_episode_steps=steps)
    result = {}
    keys = []
    i = 0
    while f"ep{i}_actions" in spec.files:
        env.reset(seed=0)
        env.unwrapped.set_state(spec[f"ep{i}_qpos"], spec[f"ep{i}_qvel"])
        obs = [env.unwrapped._get_obs()]
        rew, term, trunc, info = [], [], [], {}
        for a in spec[f"ep{i}_actions"]:
            o, r, te, tr, inf = env.step(a)
            obs.append(o)
            rew.append(r)
            term.append(te)
            trunc.append(tr)
            for k, v in inf.items():
                # An array value (Humanoid-v5's tendons) goes in whole, its numbers in order.
                info.setdefault(k, []).extend(np.ravel(np.asarray(v, dtype=np.float64)).tolist())
            if te or tr:
                break
        result[f"ep{i}_obs"] = np.array(obs, dtype=np.float64)
        result[f"ep{i}_reward"] = np.array(rew, dtype=np.float64)
        result[f"ep{i}_terminated"] = np.array(term, dtype=np.float64)
        result[f"ep{i}_truncated"] = np.array(trunc, dtype=np.float64)
        keys.append(",".join(info.keys()))
        for k, v in info.items():
            result[f"ep{i}_info_{k}"] = np.array(v, dtype=np.float64)
        i += 1
    np.savez(out, **result)
    with open(out + ".keys", "w") as f:
        f.write("\n".join(keys) + "\n")
    with open(out + ".corename", "w") as f:
        f.write(corename() + "\n")


if __name__ == "__main__":
    args = sys.argv[1:]
    if not args or len(args) % 4:
        sys.exit(f"gym_replay.py: expected groups of ENV_ID MAX_EPISODE_STEPS IN OUT, got {args}")
    for j in range(0, len(args), 4):
        main(args[j], int(args[j + 1]), args[j + 2], args[j + 3])
