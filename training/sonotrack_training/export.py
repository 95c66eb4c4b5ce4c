"""ONNX export (opset 17), static int8 quantization in the QOperator form, and the check against
onnxruntime.

tract runs QDQ graphs in float, so the int8 models are QOperator (QLinearConv, QLinearMatMul).
Only standard ops are quantized (Conv, MatMul): onnxruntime's other quantized ops live in the
com.microsoft domain, which tract does not load. The encoder's convolutions and the US branch's
matrix products (per frame and per window) are quantized; the camera branch, its Bi-GRUs and the fusion stay float, because
their inputs are poses whose useful detail (hundredths of a millimetre over a window of
centimetres) is below an 8-bit step.
"""

import os

import numpy as np
import onnx
import onnxruntime as ort
import torch
from onnxruntime.quantization import CalibrationDataReader, QuantFormat, QuantType, quantize_static
from onnxruntime.quantization.shape_inference import quant_pre_process

OPSET = 17
# The edge's graphs, their inputs and outputs (the Rust side, refine::model, expects these).
GRAPHS = {
    "us_encoder": (["us"], ["tokens"]),
    "us_frame": (["tokens"], ["features"]),
    "refine_window": (["us_features", "cam_left", "cam_right", "cam_global"], ["residual", "cam_motion", "us_motion"]),
}


def export(module, args, path, input_names, output_names):
    module.eval()
    torch.onnx.export(
        module, args, path, opset_version=OPSET, input_names=input_names, output_names=output_names, dynamo=False, do_constant_folding=True
    )
    onnx.checker.check_model(onnx.load(path))


class Reader(CalibrationDataReader):
    def __init__(self, feeds):
        self.feeds = iter(feeds)

    def get_next(self):
        return next(self.feeds, None)


def quantize(f32_path, int8_path, feeds, node_filter=None):
    """Static int8 (QOperator, per-tensor, u8 activations, s8 weights) calibrated on `feeds`."""
    pre = int8_path + ".pre.onnx"
    # Pre-processing folds constants and fuses Conv + Relu, so the quantized graph has fewer
    # quantize / dequantize hops.
    quant_pre_process(f32_path, pre, skip_symbolic_shape=True)
    model = onnx.load(pre)
    names = [n.name for n in model.graph.node if n.op_type in ("Conv", "MatMul") and (node_filter is None or node_filter(n.name))]
    quantize_static(
        pre,
        int8_path,
        Reader(feeds),
        quant_format=QuantFormat.QOperator,
        op_types_to_quantize=["Conv", "MatMul"],
        nodes_to_quantize=names,
        per_channel=False,
        activation_type=QuantType.QUInt8,
        weight_type=QuantType.QInt8,
    )
    os.remove(pre)
    q = onnx.load(int8_path)
    domains = {n.domain for n in q.graph.node if n.domain not in ("", "ai.onnx")}
    if domains:
        raise SystemExit(f"{int8_path}: quantized graph uses non-standard op domains {domains}; tract cannot load them")
    return len(names)


def run_ort(path, feeds):
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.inter_op_num_threads = 1
    sess = ort.InferenceSession(path, opts, providers=["CPUExecutionProvider"])
    return sess.run(None, feeds)


def save_vectors(folder, name, feeds, outputs, output_names):
    """Stored input vectors (and onnxruntime's outputs on them) for the Rust equivalence tests."""
    os.makedirs(folder, exist_ok=True)
    for k, v in feeds.items():
        np.save(os.path.join(folder, f"{name}.{k}.npy"), v)
    for k, v in zip(output_names, outputs):
        np.save(os.path.join(folder, f"{name}.ort.{k}.npy"), v)
