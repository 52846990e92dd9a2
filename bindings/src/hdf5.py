"""Minari's HDF5 layout with h5py, and Gymnasium's EnvSpec JSON, for bindings/src/hdf5.rs:
`main_data.hdf5` holds one group `episode_<i>` per episode, each with `observations` [T+1, ...], `actions` [T, ...] and
`rewards`, `terminations`, `truncations` [T] (Minari's HDF5Storage). Only arrays leave it.

A file is read whole through the bridge's bounded reader and opened from memory, and every
object is checked before its data is read: hard links only (an external or soft link would
open another file), no external or virtual storage (the same), plain numeric dtypes, and the
sizes the file declares within the bridge's limit (so a compressed chunk cannot inflate past
what its shape says).
"""
import io

import h5py
import numpy as np

import mjil_bridge as bridge

FIELDS = ("observations", "actions", "rewards", "terminations", "truncations")


def _member(group, name, what):
    link = group.get(name, getlink=True)
    if link is None:
        raise bridge.Refused(f"{what}: missing")
    if not isinstance(link, h5py.HardLink):
        raise bridge.Refused(f"{what}: is a {type(link).__name__}; only data inside the file is read")
    return group[name]


def _array(group, name, what, budget):
    obj = _member(group, name, what)
    if not isinstance(obj, h5py.Dataset):
        raise bridge.Refused(f"{what}: is a group, expected an array (a Box space's)")
    if obj.is_virtual or obj.external:
        raise bridge.Refused(f"{what}: its data is stored outside the file; only data inside it is read")
    if not bridge.simple_dtype(obj.dtype):
        raise bridge.Refused(f"{what}: dtype {obj.dtype} is not a plain number or bool")
    budget[0] -= obj.size
    if budget[0] < 0:
        raise bridge.Refused(f"{what}: the arrays hold more than {bridge.MAX_ELEMENTS} elements, the limit")
    return obj[()]


def load_episodes(path, first):
    """(episodes in the file, [[(field, array node)] for the first `first` (all: None)])."""
    raw = bridge.read_input(path)
    budget = [bridge.MAX_ELEMENTS]
    try:
        f = h5py.File(io.BytesIO(raw), "r")
    except OSError as e:
        raise bridge.Refused(f"not a readable HDF5 file ({e})")
    with f:
        names = set(f.keys())
        count = 0
        while f"episode_{count}" in names:
            count += 1
        others = sorted(n for n in names if n not in {f"episode_{i}" for i in range(count)})
        if others:
            raise bridge.Refused(f"{others[0]}: not an episode of 0..{count - 1} (episodes are episode_0, episode_1, ...)")
        out = []
        for i in range(count if first is None else min(first, count)):
            at = f"episode_{i}"
            group = _member(f, at, at)
            if not isinstance(group, h5py.Group):
                raise bridge.Refused(f"{at}: is an array, expected a group")
            out.append([(name, bridge.array_node(_array(group, name, f"{at}/{name}", budget), f"{at}/{name}"))
                        for name in FIELDS])
        return count, out


def dump_episodes(episodes):
    """The bytes of a main_data.hdf5 holding `episodes`: [(attrs [(name, int or float)],
    arrays [(field, array node)])], as Minari's writer lays them out."""
    buf = io.BytesIO()
    with h5py.File(buf, "w", track_order=True) as f:
        for i, (attrs, arrays) in enumerate(episodes):
            group = f.create_group(f"episode_{i}")
            for name, value in attrs:
                group.attrs[name] = np.int64(value) if isinstance(value, int) else np.float64(value)
            for name, node in arrays:
                a = bridge.build(node)
                group.create_dataset(name, data=a, chunks=True, maxshape=(None, *a.shape[1:]))
            group.create_group("infos")
    return buf.getvalue()


def env_spec_json(env_id, max_episode_steps):
    """Gymnasium's own `EnvSpec.to_json()` of `env_id` with its time limit, as Minari records
    the env a dataset was collected on (`recover_environment` makes it from this)."""
    import dataclasses

    import gymnasium

    spec = dataclasses.replace(gymnasium.spec(env_id), max_episode_steps=max_episode_steps)
    return spec.to_json()
