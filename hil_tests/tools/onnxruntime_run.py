#!/usr/bin/env python3
"""Runs an ONNX model with onnxruntime (CPU, one thread), what the edge's tract results are timed
against and, in f32, checked against (int8 is checked against qlinear_reference.py).

    onnxruntime_run.py run  MODEL OUT_DIR name=input.npy ...   # writes OUT_DIR/<output>.npy
    onnxruntime_run.py time MODEL REPEAT  name=input.npy ...   # prints {"median_ms": ...}

--x64quantprecision (among the inputs) sets onnxruntime's session.x64quantprecision: on x86-64
CPUs without VNNI its u8 x s8 kernels add pairs of products in saturating int16, and this option
has it run those products as u8 x u8, exactly (models/MODEL_CARD.md).
"""

import json
import os
import sys
import time

import numpy as np
import onnxruntime as ort


def session(path, x64quantprecision):
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.inter_op_num_threads = 1
    if x64quantprecision:
        opts.add_session_config_entry("session.x64quantprecision", "1")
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
    flags = [a for a in sys.argv[4:] if a.startswith("--")]
    if set(flags) - {"--x64quantprecision"}:
        sys.exit(__doc__)
    sess = session(model, "--x64quantprecision" in flags)
    inputs = feeds([a for a in sys.argv[4:] if not a.startswith("--")])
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
