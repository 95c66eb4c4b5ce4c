#!/usr/bin/env python3
"""Runs an ONNX model with onnxruntime (CPU, one thread), the reference the edge's tract results
are checked and timed against.

    onnxruntime_run.py run  MODEL OUT_DIR name=input.npy ...   # writes OUT_DIR/<output>.npy
    onnxruntime_run.py time MODEL REPEAT  name=input.npy ...   # prints {"median_ms": ...}
"""

import json
import os
import sys
import time

import numpy as np
import onnxruntime as ort


def session(path):
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.inter_op_num_threads = 1
    return ort.InferenceSession(path, opts, providers=["CPUExecutionProvider"])


def feeds(args):
    out = {}
    for a in args:
        name, _, path = a.partition("=")
        out[name] = np.load(path)
    return out


def main():
    if len(sys.argv) < 4 or sys.argv[1] not in ("run", "time"):
        sys.exit(__doc__)
    mode, model, arg = sys.argv[1:4]
    sess = session(model)
    inputs = feeds(sys.argv[4:])
    if mode == "run":
        os.makedirs(arg, exist_ok=True)
        for o, v in zip(sess.get_outputs(), sess.run(None, inputs)):
            np.save(os.path.join(arg, o.name + ".npy"), v)
        return
    for _ in range(20):
        sess.run(None, inputs)
    times = []
    for _ in range(int(arg)):
        t = time.perf_counter()
        sess.run(None, inputs)
        times.append((time.perf_counter() - t) * 1e3)
    print(json.dumps({"median_ms": float(np.median(times)), "onnxruntime": ort.__version__}))


if __name__ == "__main__":
    main()
