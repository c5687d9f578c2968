"""Online recognition cost: one frame's update against a full-window forward pass, same network.

The online recogniser (``intent.online.OnlineRecognizer``) updates its causal convolutions
incrementally when a 100 Hz frame arrives. The baseline is what a recogniser without that would
do per frame: run the same network (default architecture, ``"average"`` head, batch 1, torch
eval mode, no grad) over the whole window seen so far. Both on one thread, in the same run;
p50 and p99 over every frame of a stream. Weights are random: they do not change the cost.

Usage: python benchmarks/online_update_cost.py [--frames 3000] [--window 1000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from threadpoolctl import threadpool_limits

from intent.model import IntentModel, LabelMap
from intent.network import IntentNet, IntentNetConfig
from intent.online import OnlineRecognizer
from intent.recording import JOINT_CHANNELS
from intent.standardizer import ChannelStandardizer


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=3000, help="frames streamed (default 3000 = 30 s)")
    parser.add_argument("--window", type=int, default=1000, help="full-window length [frames] (default 1000)")
    parser.add_argument("--passes", type=int, default=300, help="full-window passes timed (default 300)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    threadpool_limits(1)  # numpy's BLAS too: the recogniser's products run there
    torch.manual_seed(0)
    config = IntentNetConfig(num_classes=7)
    model = IntentModel(
        IntentNet(config).eval(),
        ChannelStandardizer(np.zeros(24, np.float32), np.ones(24, np.float32)),
        LabelMap(tuple(range(1, 8)), tuple(f"task{i}" for i in range(1, 8))),
        JOINT_CHANNELS,
    )
    frames = np.cumsum(np.random.default_rng(0).normal(0, 0.05, size=(args.frames, 24)), axis=0).astype(np.float32)

    recogniser = OnlineRecognizer(model)
    for frame in frames[:200]:  # warm up
        recogniser.update(frame)
    recogniser.reset()
    update_us = np.empty(args.frames)
    for index, frame in enumerate(frames):
        start = time.perf_counter()
        recogniser.update(frame)
        update_us[index] = (time.perf_counter() - start) * 1e6

    window = torch.from_numpy(frames[: args.window].T[None].copy())
    full_us = np.empty(args.passes)
    with torch.no_grad():
        for _ in range(20):
            model.net(window)
        for index in range(args.passes):
            start = time.perf_counter()
            model.net(window)
            full_us[index] = (time.perf_counter() - start) * 1e6

    p50, p99 = np.percentile(update_us, [50, 99])
    f50, f99 = np.percentile(full_us, [50, 99])
    print(
        f"network: widths {config.widths}, kernels {config.kernel_sizes}, dense {config.dense_units}, 7 classes, 1 thread"
    )
    print(f"online update per frame:          p50 {p50:7.1f} us   p99 {p99:7.1f} us   ({args.frames} frames)")
    print(f"full-window pass ({args.window} frames): p50 {f50:7.1f} us   p99 {f99:7.1f} us   ({args.passes} passes)")
    print(f"update / full-window at p50: {p50 / f50:.3f}  (target: update <= 250 us p50)")


if __name__ == "__main__":
    main()
