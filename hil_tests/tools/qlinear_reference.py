#!/usr/bin/env python3
"""An independent numpy evaluation of the shipped ONNX models, the reference the int8 results of
tract and onnxruntime are judged by (edge/tests/refine.rs).

The integer operators are evaluated exactly as the ONNX spec defines them: QLinearConv and
QLinearMatMul accumulate (x - x_zero_point) * (w - w_zero_point) (+ bias) in integers (an int32
overflow is an error, not a wrap), requantize with the real multiplier x_scale * w_scale / y_scale
and round half to even; QuantizeLinear divides, rounds half to even and saturates. Float
operators are computed in float64 and stored as float32, as an engine stores every tensor between
operators, so each one is correctly rounded whatever summation order an engine uses. Only the
operators and attributes the models in models/ use are implemented; anything else is an error
naming the node.

    qlinear_reference.py run MODEL OUT_DIR name=input.npy ...

writes OUT_DIR/<output>.npy, like onnxruntime_run.py's `run`, and OUT_DIR/<output>.ambiguity.npy:
per value, how far an engine's result may legitimately be from the reference because a rounding
in the graph is too close to a tie to be decided by float32 arithmetic. Every value that rounding
put out within TIE_MARGIN of a tie is flipped to the other side, one at a time, the rest of the
graph run again, and the changes of the outputs summed. It prints a JSON line: those values'
number, the closest approach to a tie, the largest int32 accumulator and the number of u8 x s8
products (the kernels whose speed tricks saturate on some CPUs, models/MODEL_CARD.md).
"""

import json
import os
import sys

import numpy as np
import onnx
from onnx import helper, numpy_helper

F32, F64 = np.float32, np.float64
# In quanta. An engine's float32 input to a QuantizeLinear differs from the correctly rounded one
# by up to 4.7e-5 quanta on the stored vectors (tract; onnxruntime 3.9e-5); a float32 multiplier
# or x / scale moves a value by at most 2^-23 of it, 3.1e-5 quanta at 255. Either can move a
# value that close to a tie across it.
TIE_MARGIN = 1e-4
INT32 = (-(2**31), 2**31 - 1)


class Unsupported(Exception):
    pass


class Overflow(Exception):
    pass


def f32(x):
    return np.asarray(x, dtype=F64).astype(F32)


def wide(x):
    """Floats as float64 (exact), integers as int64."""
    x = np.asarray(x)
    return x.astype(F64) if x.dtype.kind == "f" else x.astype(np.int64)


def tie_distance(exact):
    """How far each value is from a rounding tie, in quanta."""
    return np.abs(exact - np.floor(exact) - 0.5)


class Evaluator:
    def __init__(self, model):
        self.graph = model.graph
        self.values = {i.name: numpy_helper.to_array(i) for i in self.graph.initializer}
        # Each requantizing node's values before rounding with its zero point, and its
        # accumulators' largest magnitude.
        self.exact = {}
        self.max_abs_acc = {}

    def run(self, feeds):
        for i in self.graph.input:
            if i.name not in self.values:
                self.values[i.name] = np.asarray(feeds[i.name])
        self.evaluate(self.graph.node)
        return [self.values[o.name] for o in self.graph.output]

    def evaluate(self, nodes):
        for node in nodes:
            op = getattr(self, "op_" + node.op_type, None)
            if op is None or node.domain not in ("", "ai.onnx"):
                raise Unsupported(f"node {node.name!r}: operator {node.domain or 'ai.onnx'}.{node.op_type} is not implemented")
            attrs = {a.name: helper.get_attribute_value(a) for a in node.attribute}
            inputs = [self.values[n] if n else None for n in node.input]
            self.node = node
            outputs = op(inputs, attrs)
            outputs = outputs if isinstance(outputs, tuple) else (outputs,)
            for name, value in zip(node.output, outputs):
                if name:
                    self.values[name] = value

    def ambiguity(self):
        """Per output, the summed change of each value when one rounding within TIE_MARGIN of a
        tie goes the other way (after `run`)."""
        values, exact, acc = self.values, self.exact, self.max_abs_acc
        base = [values[o.name] for o in self.graph.output]
        bound = [np.zeros(b.shape, F64) for b in base]
        for k, node in enumerate(self.graph.node):
            name = node.output[0]
            if name not in exact:
                continue
            q, (e, zp) = values[name], exact[name]
            info = np.iinfo(q.dtype)
            for ix in map(tuple, np.argwhere(tie_distance(e) < TIE_MARGIN)):
                flipped = q.copy()
                # The other side of the tie, saturated like the value itself.
                other = np.floor(e[ix]) + (1 if np.rint(e[ix]) == np.floor(e[ix]) else 0)
                flipped[ix] = np.clip(other + int(zp), info.min, info.max)
                self.values, self.exact, self.max_abs_acc = dict(values), {}, {}
                self.values[name] = flipped
                self.evaluate(self.graph.node[k + 1 :])
                for b, o, out in zip(bound, base, self.graph.output):
                    b += np.abs(wide(self.values[out.name]) - wide(o))
        self.values, self.exact, self.max_abs_acc = values, exact, acc
        return [f32(b) for b in bound]

    def summary(self):
        d = [tie_distance(e) for e, _ in self.exact.values()]
        products = [n for n in self.graph.node if n.op_type in ("QLinearConv", "QLinearMatMul")]
        return {
            "near_ties": int(sum(np.count_nonzero(x < TIE_MARGIN) for x in d)),
            "tie_margin_quanta": TIE_MARGIN,
            "closest_tie_quanta": float(min((x.min() for x in d), default=0.5)),
            "max_abs_acc": max(self.max_abs_acc.values(), default=0),
            "u8s8_products": sum(self.values[n.input[0]].dtype == np.uint8 and self.values[n.input[3]].dtype == np.int8 for n in products),
        }

    def only(self, attrs, **allowed):
        """Rejects attributes (or values of them) this evaluator does not implement."""
        for k, v in attrs.items():
            if k not in allowed or (allowed[k] is not None and v not in allowed[k]):
                raise Unsupported(f"node {self.node.name!r}: {self.node.op_type} with {k}={v!r} is not implemented")

    # Quantization.

    def requantize(self, exact, zp):
        """round_half_even(exact) + zero point, saturated to the zero point's type."""
        self.exact[self.node.output[0]] = (exact, zp)
        info = np.iinfo(zp.dtype)
        return np.clip(np.rint(exact) + int(zp), info.min, info.max).astype(zp.dtype)

    def arity(self, inputs, n):
        if len(inputs) != n or any(x is None for x in inputs):
            raise Unsupported(f"node {self.node.name!r}: {self.node.op_type} with other than its {n} inputs is not implemented")

    def per_tensor(self, *params):
        for p in params:
            if p is not None and p.size != 1:
                raise Unsupported(f"node {self.node.name!r}: {self.node.op_type} with per-axis parameters is not implemented")

    def op_QuantizeLinear(self, i, a):
        self.only(a)
        x, scale, zp = i[0], i[1], i[2]
        self.per_tensor(scale, zp)
        return self.requantize(wide(x) / F64(scale), zp)

    def op_DequantizeLinear(self, i, a):
        self.only(a)
        x, scale, zp = i[0], i[1], i[2]
        self.per_tensor(scale, zp)
        return f32((x.astype(np.int64) - int(zp)) * F64(scale))

    def integer(self, acc, x_scale, w_scale, y_scale, y_zp):
        if acc.min() < INT32[0] or acc.max() > INT32[1]:
            raise Overflow(f"node {self.node.name!r}: the int32 accumulator overflows ({acc.min()}, {acc.max()})")
        self.max_abs_acc[self.node.output[0]] = int(np.abs(acc).max())
        return self.requantize(acc.astype(F64) * (F64(x_scale) * F64(w_scale) / F64(y_scale)), y_zp)

    def op_QLinearMatMul(self, i, a):
        self.only(a)
        x, xs, xz, w, ws, wz, ys, yz = i
        self.per_tensor(xs, xz, ws, wz, ys, yz)
        acc = np.matmul(x.astype(np.int64) - int(xz), w.astype(np.int64) - int(wz))
        return self.integer(acc, xs, ws, ys, yz)

    def op_QLinearConv(self, i, a):
        self.only(a, auto_pad=[b"NOTSET"], dilations=[[1, 1]], group=[1], kernel_shape=None, pads=None, strides=None)
        self.arity(i, 9)
        x, xs, xz, w, ws, wz, ys, yz, bias = i
        self.per_tensor(xs, xz, ws, wz, ys, yz)
        acc = conv2d(x.astype(np.int64) - int(xz), w.astype(np.int64) - int(wz), a["pads"], a["strides"])
        return self.integer(acc + bias.astype(np.int64)[None, :, None, None], xs, ws, ys, yz)

    # Float operators.

    def op_Conv(self, i, a):
        self.only(a, dilations=[[1, 1]], group=[1], kernel_shape=None, pads=None, strides=None)
        self.arity(i, 3)
        return f32(conv2d(wide(i[0]), wide(i[1]), a["pads"], a["strides"]) + wide(i[2])[None, :, None, None])

    def op_MatMul(self, i, a):
        self.only(a)
        return f32(np.matmul(wide(i[0]), wide(i[1])))

    def op_Gemm(self, i, a):
        self.only(a, alpha=[1.0], beta=[1.0], transA=[0], transB=[0])
        self.arity(i, 3)
        return f32(wide(i[0]) @ wide(i[1]) + wide(i[2]))

    def elementwise(self, i, a, fn):
        self.only(a)
        x, y = np.asarray(i[0]), np.asarray(i[1])
        if x.dtype.kind == "f":
            return f32(fn(wide(x), wide(y)))
        return fn(x, y).astype(x.dtype)

    def op_Add(self, i, a):
        return self.elementwise(i, a, np.add)

    def op_Sub(self, i, a):
        return self.elementwise(i, a, np.subtract)

    def op_Mul(self, i, a):
        return self.elementwise(i, a, np.multiply)

    def op_Div(self, i, a):
        if np.asarray(i[0]).dtype.kind != "f":
            raise Unsupported(f"node {self.node.name!r}: integer Div is not implemented")
        return self.elementwise(i, a, np.divide)

    def op_Equal(self, i, a):
        self.only(a)
        return np.equal(i[0], i[1])

    def op_Where(self, i, a):
        self.only(a)
        return np.where(i[0], i[1], i[2])

    def op_Relu(self, i, a):
        self.only(a)
        return np.maximum(i[0], 0).astype(i[0].dtype)

    def op_Tanh(self, i, a):
        self.only(a)
        return f32(np.tanh(wide(i[0])))

    def op_Softmax(self, i, a):
        self.only(a, axis=[-1])
        x = wide(i[0])
        e = np.exp(x - x.max(axis=-1, keepdims=True))
        return f32(e / e.sum(axis=-1, keepdims=True))

    def op_LayerNormalization(self, i, a):
        self.only(a, axis=[-1], epsilon=None, stash_type=[1])
        self.arity(i, 3)
        if len(self.node.output) > 1:
            raise Unsupported(f"node {self.node.name!r}: LayerNormalization's mean and inverse deviation outputs are not implemented")
        x = wide(i[0])
        mean = x.mean(axis=-1, keepdims=True)
        var = ((x - mean) ** 2).mean(axis=-1, keepdims=True)
        return f32((x - mean) / np.sqrt(var + F64(a["epsilon"])) * wide(i[1]) + wide(i[2]))

    def op_ReduceL2(self, i, a):
        self.only(a, axes=None, keepdims=[0, 1])
        return f32(np.sqrt((wide(i[0]) ** 2).sum(axis=tuple(a["axes"]), keepdims=bool(a.get("keepdims", 1)))))

    def op_ReduceMean(self, i, a):
        self.only(a, axes=None, keepdims=[0, 1])
        return f32(wide(i[0]).mean(axis=tuple(a["axes"]), keepdims=bool(a.get("keepdims", 1))))

    def op_ReduceSum(self, i, a):
        self.only(a, keepdims=[0, 1], noop_with_empty_axes=[0])
        self.arity(i, 2)
        return f32(wide(i[0]).sum(axis=tuple(int(x) for x in i[1]), keepdims=bool(a.get("keepdims", 1))))

    def op_GRU(self, i, a):
        """ONNX GRU, bidirectional, default activations (sigmoid, tanh), gates z, r, h, the reset
        gate applied after the recurrent product (linear_before_reset), layout 0."""
        self.only(a, direction=[b"bidirectional"], hidden_size=None, layout=[0], linear_before_reset=[1])
        if len(i) != 6 or i[3] is None or i[4] is not None or i[5] is None:
            raise Unsupported(f"node {self.node.name!r}: GRU with other than X, W, R, B and initial_h is not implemented")
        x, W, R, B, h0 = wide(i[0]), wide(i[1]), wide(i[2]), wide(i[3]), wide(i[5])
        sigmoid = lambda v: 1.0 / (1.0 + np.exp(-v))  # noqa: E731
        steps = x.shape[0]
        Y = np.zeros((steps, 2, x.shape[1], a["hidden_size"]))
        for d, order in enumerate([range(steps), reversed(range(steps))]):
            Wz, Wr, Wh = np.split(W[d], 3)
            Rz, Rr, Rh = np.split(R[d], 3)
            Wbz, Wbr, Wbh, Rbz, Rbr, Rbh = np.split(B[d], 6)
            h = h0[d]
            for t in order:
                z = sigmoid(x[t] @ Wz.T + h @ Rz.T + Wbz + Rbz)
                r = sigmoid(x[t] @ Wr.T + h @ Rr.T + Wbr + Rbr)
                n = np.tanh(x[t] @ Wh.T + r * (h @ Rh.T + Rbh) + Wbh)
                h = (1 - z) * n + z * h
                Y[t, d] = h
        # Y_h: each direction's state after its last step (the reverse one's is at t = 0).
        return f32(Y), f32(np.stack([Y[-1, 0], Y[0, 1]]))

    # Shapes and data movement.

    def op_Constant(self, i, a):
        self.only(a, value=None)
        return numpy_helper.to_array(a["value"])

    def op_ConstantOfShape(self, i, a):
        self.only(a, value=None)
        value = numpy_helper.to_array(a["value"])
        return np.full(tuple(int(d) for d in i[0]), value.reshape(-1)[0], dtype=value.dtype)

    def op_Identity(self, i, a):
        self.only(a)
        return i[0]

    def op_Shape(self, i, a):
        self.only(a)
        return np.array(i[0].shape, dtype=np.int64)

    def op_Expand(self, i, a):
        self.only(a)
        return np.broadcast_to(i[0], np.broadcast_shapes(i[0].shape, tuple(int(d) for d in i[1]))).copy()

    def op_Reshape(self, i, a):
        self.only(a, allowzero=[0])
        shape = [int(d) if d != 0 else i[0].shape[k] for k, d in enumerate(i[1])]
        return i[0].reshape(shape)

    def op_Transpose(self, i, a):
        self.only(a, perm=None)
        return np.transpose(i[0], a["perm"])

    def op_Unsqueeze(self, i, a):
        self.only(a)
        rank = i[0].ndim + len(i[1])
        return np.expand_dims(i[0], tuple(int(d) % rank for d in i[1]))

    def op_Concat(self, i, a):
        self.only(a, axis=None)
        return np.concatenate(i, axis=a["axis"])

    def op_Gather(self, i, a):
        self.only(a, axis=None)
        return np.take(i[0], i[1].astype(np.int64), axis=a.get("axis", 0))

    def op_Slice(self, i, a):
        self.only(a)
        # Steps are optional (the f32 encoder's Slice has none); axes are always there.
        self.arity(i[:4], 4)
        x, starts, ends, axes = i[:4]
        steps = i[4] if len(i) > 4 else np.ones_like(starts)
        index = [slice(None)] * x.ndim
        for s, e, ax, st in zip(starts, ends, axes, steps):
            index[int(ax)] = slice(int(s), int(e), int(st))
        return x[tuple(index)]


def conv2d(x, w, pads, strides):
    """NCHW convolution (cross-correlation, group 1, dilation 1), in the inputs' own dtype."""
    n, c, h, wd = x.shape
    m, cw, kh, kw = w.shape
    assert c == cw, (x.shape, w.shape)
    top, left, bottom, right = pads
    xp = np.zeros((n, c, h + top + bottom, wd + left + right), dtype=x.dtype)
    xp[:, :, top : top + h, left : left + wd] = x
    sh, sw = strides
    oh, ow = (xp.shape[2] - kh) // sh + 1, (xp.shape[3] - kw) // sw + 1
    y = np.zeros((n, m, oh, ow), dtype=np.result_type(x, w))
    for ky in range(kh):
        for kx in range(kw):
            patch = xp[:, :, ky : ky + sh * oh : sh, kx : kx + sw * ow : sw]
            y += np.einsum("nchw,mc->nmhw", patch, w[:, :, ky, kx])
    return y


def feeds(args):
    out = {}
    for a in args:
        name, _, path = a.partition("=")
        out[name] = np.load(path)
    return out


def main():
    if len(sys.argv) < 4 or sys.argv[1] != "run":
        sys.exit(__doc__)
    model, out_dir = sys.argv[2:4]
    ev = Evaluator(onnx.load(model))
    try:
        outputs = ev.run(feeds(sys.argv[4:]))
    except (Unsupported, Overflow) as e:
        sys.exit(f"{model}: {e}")
    os.makedirs(out_dir, exist_ok=True)
    for o, v, amb in zip(ev.graph.output, outputs, ev.ambiguity()):
        # C order: the Rust side reads only that, and a Transpose leaves a view in another.
        np.save(os.path.join(out_dir, o.name + ".npy"), np.ascontiguousarray(v))
        np.save(os.path.join(out_dir, o.name + ".ambiguity.npy"), np.ascontiguousarray(amb))
    print(json.dumps(ev.summary()))


if __name__ == "__main__":
    main()
