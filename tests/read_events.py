"""Reads a run's TensorBoard scalars and images with tensorboard's own EventAccumulator.

Usage: python tests/read_events.py LOGDIR  -> prints one line per tag:
  TAG<TAB>step:value,...                     for scalars
  image:TAG<TAB>step:WIDTHxHEIGHT:FORMAT,... for images (FORMAT: GIF89a, PNG, ...)
"""
import sys

from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

acc = EventAccumulator(sys.argv[1], size_guidance={"images": 0})
acc.Reload()
for tag in sorted(acc.Tags()["scalars"]):
    print(tag + "\t" + ",".join(f"{e.step}:{e.value!r}" for e in acc.Scalars(tag)))
for tag in sorted(acc.Tags()["images"]):
    entries = []
    for e in acc.Images(tag):
        kind = e.encoded_image_string[:6].decode("ascii", "replace").strip("\x89\r\n")
        entries.append(f"{e.step}:{e.width}x{e.height}:{kind}")
    print("image:" + tag + "\t" + ",".join(entries))
