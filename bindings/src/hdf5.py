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
import math

import h5py
import numpy as np
from h5py import h5d, h5g, h5l, h5o, h5s

import mjil_bridge as bridge

FIELDS = ("observations", "actions", "rewards", "terminations", "truncations")


# h5py's low-level API: a third of the high-level one's time per array (5 arrays an episode).
LINK_KINDS = {h5l.TYPE_SOFT: "a soft link", h5l.TYPE_EXTERNAL: "an external link"}


def _open(gid, name, what):
    """Object `name` of group `gid`, a hard link: any other would open another file."""
    key = name.encode()
    if not gid.links.exists(key):
        raise bridge.Refused(f"{what}: missing")
    kind = gid.links.get_info(key).type
    if kind != h5l.TYPE_HARD:
        raise bridge.Refused(f"{what}: is {LINK_KINDS.get(kind, 'a user-defined link')}; only data inside the file is read")
    return h5o.open(gid, key)


def _array(gid, name, what, budget):
    d = _open(gid, name, what)
    if not isinstance(d, h5d.DatasetID):
        raise bridge.Refused(f"{what}: is a group, expected an array (a Box space's)")
    plist = d.get_create_plist()
    if plist.get_layout() == h5d.VIRTUAL or plist.get_external_count() > 0:
        raise bridge.Refused(f"{what}: its data is stored outside the file; only data inside it is read")
    if not bridge.simple_dtype(d.dtype):
        raise bridge.Refused(f"{what}: dtype {d.dtype} is not a plain number or bool")
    size = math.prod(d.shape)
    budget[0] -= size
    if budget[0] < 0:
        raise bridge.Refused(f"{what}: the arrays hold more than {bridge.MAX_ELEMENTS} elements, the limit")
    out = np.empty(d.shape, dtype=d.dtype)
    if size:
        d.read(h5s.ALL, h5s.ALL, out)
    return out


def load_episodes(path, first):
    """(episodes in the file, the rows of each field in each episode read, {field: array node
    of those episodes' arrays one after another}): five transfers instead of five an episode."""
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
        episodes = {f"episode_{i}" for i in range(count)}
        others = sorted(names - episodes)
        if others:
            raise bridge.Refused(f"{others[0]}: not an episode of 0..{count - 1} (episodes are episode_0, episode_1, ...)")
        arrays = {name: [] for name in FIELDS}
        for i in range(count if first is None else min(first, count)):
            at = f"episode_{i}"
            gid = _open(f.id, at, at)
            if not isinstance(gid, h5g.GroupID):
                raise bridge.Refused(f"{at}: is an array, expected a group")
            for name in FIELDS:
                a = _array(gid, name, f"{at}/{name}", budget)
                if a.ndim == 0:
                    raise bridge.Refused(f"{at}/{name}: is a scalar, expected an array over the episode's steps")
                seen = arrays[name]
                if seen and (a.shape[1:], a.dtype) != (seen[0].shape[1:], seen[0].dtype):
                    raise bridge.Refused(f"{at}/{name}: has shape {a.shape} and dtype {a.dtype}, episode_0's "
                                         f"rows are {seen[0].shape[1:]} of {seen[0].dtype}")
                seen.append(a)
        rows = [[a.shape[0] for a in arrays[name]] for name in FIELDS]
        joined = {name: bridge.array_node(np.concatenate(arrays[name]) if arrays[name] else np.empty(0), name)
                  for name in FIELDS}
        return count, rows, [(name, joined[name]) for name in FIELDS]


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
