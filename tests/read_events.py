"""Reads a run's TensorBoard scalars with tensorboard's own EventAccumulator.

Usage: python tests/read_events.py LOGDIR  -> prints one line per tag: TAG<TAB>step:value,...
"""
import sys

from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

acc = EventAccumulator(sys.argv[1])
acc.Reload()
for tag in sorted(acc.Tags()["scalars"]):
    print(tag + "\t" + ",".join(f"{e.step}:{e.value!r}" for e in acc.Scalars(tag)))
