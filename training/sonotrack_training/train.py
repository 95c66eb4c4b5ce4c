"""Trains the camera branch, the US branch and the fusion in turn, then exports the edge's two
ONNX graphs in f32 and int8, checks them with onnxruntime and writes the model card's figures.

    sonotrack-train --data bench_out/train_data --out models/

Every session folder under --data but the --val ones trains; --val sessions are held out for
validation and for calibrating the int8 quantization.
"""

import argparse
import json
import math
import os
import random
import time

import numpy as np
import torch

from . import data, export, losses
from .models import CameraBranch, Fusion, RefineWindow, UsBranch, UsEncoder, UsFrame, parameter_bytes, US_SIDE, WINDOW


def log(msg):
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)


def schedule(opt, base_lr, step, total, warmup):
    lr = base_lr * (step + 1) / warmup if step < warmup else base_lr * 0.5 * (1 + math.cos(math.pi * (step - warmup) / max(1, total - warmup)))
    for g in opt.param_groups:
        g["lr"] = lr


def channel_std(x):
    return x.reshape(-1, 6).std(0).clamp_min(1e-4)


def augment(batch, gen, train):
    if not train:
        return batch
    b = data.reverse(batch, torch.rand(batch["us"].shape[0], generator=gen) < 0.5)
    b["us"] = data.cutout(b["us"], torch.rand(b["us"].shape[0], generator=gen) < 0.5, generator=gen)
    return b


def batches(n, size, gen):
    order = torch.randperm(n, generator=gen).tolist()
    for i in range(0, n - size + 1, size):
        yield order[i : i + size]


def train_stage(name, params, step_fn, windows, epochs, batch, lr, gen, val_fn, keep_best=None):
    """Trains `epochs` epochs (one warm-up epoch, then cosine decay). With `keep_best`, a
    (score, state, restore) triple of callables, the epoch that scored lowest on validation is
    the one kept."""
    opt = torch.optim.AdamW(params, lr=lr, weight_decay=1e-4)
    steps_per_epoch = max(1, len(windows) // batch)
    total = epochs * steps_per_epoch
    step = 0
    best = None
    begun = time.time()
    for epoch in range(epochs):
        run = []
        for picks in batches(len(windows), batch, gen):
            schedule(opt, lr, step, total, steps_per_epoch)
            loss = step_fn(windows.batch(picks))
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(params, 1.0)
            opt.step()
            run.append(loss.item())
            step += 1
        log(f"{name} epoch {epoch + 1}/{epochs}: loss {np.mean(run):.4f}; {val_fn()}; {time.time() - begun:.0f} s")
        if keep_best is not None:
            score, state, _ = keep_best
            v = score()
            if best is None or v < best[0]:
                best = (v, state(), epoch + 1)
    if keep_best is not None:
        keep_best[2](best[1])
        log(f"{name}: kept epoch {best[2]} (validation {best[0]:.4f})")
    return time.time() - begun


def count_macs(module, args):
    """Multiply-accumulates of one forward pass in Conv2d, Linear and GRU layers (the attention
    score and value products, a few percent here, are not counted)."""
    total = [0]

    def conv(m, i, o):
        total[0] += o.numel() * m.in_channels // m.groups * m.kernel_size[0] * m.kernel_size[1]

    def linear(m, i, o):
        total[0] += o.numel() * m.in_features

    def gru(m, i, o):
        steps = i[0].shape[0] * i[0].shape[1]
        dirs = 2 if m.bidirectional else 1
        total[0] += steps * dirs * 3 * (m.input_size * m.hidden_size + m.hidden_size * m.hidden_size)

    hooks = []
    for m in module.modules():
        for kind, fn in ((torch.nn.Conv2d, conv), (torch.nn.Linear, linear), (torch.nn.GRU, gru)):
            if isinstance(m, kind):
                hooks.append(m.register_forward_hook(fn))
    with torch.no_grad():
        module(*args)
    for h in hooks:
        h.remove()
    return total[0]


def motion_error(pred, gt):
    """Mean translation error (mm) of the 15-step composition: how far a window's end drifts."""
    p, g = losses.compose_horizon(losses.se3.to_rt(pred), 15), losses.compose_horizon(losses.se3.to_rt(gt), 15)
    return (p[1] - g[1]).norm(dim=-1).mean().item()


def main(argv=None):
    ap = argparse.ArgumentParser(prog="sonotrack-train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="folder of refine-dataset session folders")
    ap.add_argument("--val", nargs="+", default=["zigzag_9402"], help="session folders held out (validation, int8 calibration)")
    ap.add_argument("--out", required=True, help="models folder to write (ONNX, test vectors, training report)")
    ap.add_argument("--camera-epochs", type=int, default=12)
    ap.add_argument("--us-epochs", type=int, default=4)
    ap.add_argument("--fusion-epochs", type=int, default=20)
    ap.add_argument("--start-weight", type=float, default=4.0, help="weight in the fusion's loss of a stream's first frame (and its rested copies)")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args(argv)

    torch.manual_seed(args.seed)
    random.seed(args.seed)
    torch.set_num_threads(args.threads)
    gen = torch.Generator().manual_seed(args.seed)
    folders = sorted(os.path.join(args.data, d) for d in os.listdir(args.data) if os.path.isdir(os.path.join(args.data, d)))
    val_names = set(args.val)
    train_s = data.load([f for f in folders if os.path.basename(f) not in val_names])
    val_s = data.load([f for f in folders if os.path.basename(f) in val_names])
    if not train_s or not val_s:
        raise SystemExit(f"{args.data}: need training and validation sessions (validation: {sorted(val_names)})")
    train_w, val_w = data.Windows(train_s), data.Windows(val_s)
    log(f"{len(train_w)} training windows from {len(train_s)} sessions, {len(val_w)} validation windows from {[s.name for s in val_s]}")
    all_train = train_w.batch(range(len(train_w)), with_us=False)
    val_all = val_w.batch(range(len(val_w)))

    camera, encoder, frame_net, us, fusion = CameraBranch(), UsEncoder(), UsFrame(), UsBranch(), Fusion()
    camera.norm.scale.copy_(channel_std(all_train["cam_left"][:, 1:]))
    camera.motion_scale.scale.copy_(channel_std(all_train["gt_motion"]))
    us.motion_scale.scale.copy_(channel_std(all_train["gt_motion"]))
    fusion.global_norm.scale.copy_(channel_std(all_train["cam_global"]))
    fusion.step_norm.scale.copy_(channel_std(all_train["cam_global"][:, 1:] - all_train["cam_global"][:, :-1]))
    fusion.residual_scale.scale.copy_(channel_std(all_train["gt_residual"]))
    motion_scale = camera.motion_scale.scale
    report = {"arguments": dict(vars(args)), "windows": {"train": len(train_w), "val": len(val_w)}, "sessions": {"train": [s.name for s in train_s], "val": [s.name for s in val_s]}}
    torch.manual_seed(args.seed)

    # Stage 1: the camera branch.
    cam_loss = losses.MultiScalePoseLoss()

    def cam_step(b):
        b = augment(b, gen, True)
        q, m = camera(b["cam_left"], b["cam_right"])
        return cam_loss(m, b["gt_motion"]) + 0.1 * losses.correlation_loss(m, b["gt_motion"], motion_scale) + 0.1 * losses.triplet_loss(q, b["gt_motion"], motion_scale)

    def cam_val():
        with torch.no_grad():
            _, m = camera(val_all["cam_left"], val_all["cam_right"])
            raw = motion_error(val_all["cam_left"][:, 1:], val_all["gt_motion"])
            return f"validation 15-frame drift {motion_error(m, val_all['gt_motion']):.4f} mm (left view's own motion {raw:.4f} mm)"

    t_cam = train_stage("camera", list(camera.parameters()) + list(cam_loss.parameters()), cam_step, train_w, args.camera_epochs, 64, 2e-3, gen, cam_val)

    # Stage 2: the US branch (encoder once per frame of each window).
    us_loss = losses.MultiScalePoseLoss()

    def frame_features(frames):
        """(B, 20, 64, 64) window frames with context -> per-frame features (B, 16, K + 1, D)."""
        b, n = frames.shape[:2]
        t = encoder(frames.reshape(b * n, 1, US_SIDE, US_SIDE))
        t = t.reshape(b, n, *t.shape[1:])
        triples = torch.stack([t[:, j - 2 : j + 1] for j in range(2, 2 + WINDOW)], 1)
        g = frame_net(triples.reshape(b * WINDOW, *triples.shape[2:]))
        return g.reshape(b, WINDOW, *g.shape[1:])

    def us_forward(frames):
        return us(frame_features(frames))

    def us_step(b):
        b = augment(b, gen, True)
        h, m = us_forward(b["us"])
        return us_loss(m, b["gt_motion"]) + 0.1 * losses.correlation_loss(m, b["gt_motion"], motion_scale) + 0.1 * losses.triplet_loss(h, b["gt_motion"], motion_scale)

    def us_val():
        with torch.no_grad():
            ms = [us_forward(val_all["us"][i : i + 64])[1] for i in range(0, len(val_w), 64)]
            m = torch.cat(ms)
            still = motion_error(torch.zeros_like(val_all["gt_motion"]), val_all["gt_motion"])
            return f"validation 15-frame drift {motion_error(m, val_all['gt_motion']):.4f} mm (standing still {still:.4f} mm)"

    us_params = list(encoder.parameters()) + list(frame_net.parameters()) + list(us.parameters()) + list(us_loss.parameters())
    t_us = train_stage("us", us_params, us_step, train_w, args.us_epochs, 16, 1e-3, gen, us_val)

    # Stage 3: the fusion, on the frozen branches' features (computed once, both directions).
    for m in (camera, encoder, frame_net, us):
        m.eval()
        for p in m.parameters():
            p.requires_grad_(False)

    def features(b):
        with torch.no_grad():
            q, _ = camera(b["cam_left"], b["cam_right"])
            hs = [us_forward(b["us"][i : i + 64])[0] for i in range(0, b["us"].shape[0], 64)]
            return q, torch.cat(hs)

    def start_features(b, pad):
        """The branches' features of the windows the edge runs where a stream begins (`pad`
        rested frames first), from real windows beginning at the stream's first frame: the
        frame features are gathered (the edge reuses the first frame's), then the window half runs."""
        with torch.no_grad():
            g = torch.cat([frame_features(b["us"][i : i + 64]) for i in range(0, b["us"].shape[0], 64)])
            p = data.start_of_segment({k: b[k] for k in ("cam_left", "cam_right", "cam_global", "gt_residual")} | {"g": g}, pad)
            q, _ = camera(p["cam_left"], p["cam_right"])
            h, _ = us(p["g"])
        return q, h, p

    log("fusion: computing the frozen branches' features")
    parts = {"q": [], "h": [], "cam_global": [], "gt_residual": [], "weight": []}
    for i in range(0, len(train_w), 256):
        chunk = train_w.batch(range(i, min(i + 256, len(train_w))))
        for b in (chunk, data.reverse(chunk, torch.ones(chunk["cam_left"].shape[0], dtype=torch.bool))):
            q, h = features(b)
            for k, v in (("q", q), ("h", h), ("cam_global", b["cam_global"]), ("gt_residual", b["gt_residual"])):
                parts[k].append(v)
            parts["weight"].append(torch.ones(q.shape[0], WINDOW))
        # Every window also as the start of a stream, 1 to 15 rested frames, one in three of
        # them (the edge runs one such window per frame of a stream's first 15). The rested
        # frames and the first real one are the stream's first frame, weighted by --start-weight:
        # trajectories are compared aligned at their first frame, so its error is every frame's.
        pick = torch.rand(chunk["us"].shape[0], generator=gen) < 1 / 3
        if pick.any():
            sub = {k: v[pick] for k, v in chunk.items()}
            pad = torch.randint(1, WINDOW, (int(pick.sum()),), generator=gen)
            q, h, p = start_features(sub, pad)
            for k, v in (("q", q), ("h", h), ("cam_global", p["cam_global"]), ("gt_residual", p["gt_residual"])):
                parts[k].append(v)
            first = torch.arange(WINDOW)[None, :] <= pad[:, None]
            parts["weight"].append(1.0 + (args.start_weight - 1.0) * first.float())
    fusion_set = {k: torch.cat(v) for k, v in parts.items()}
    val_q, val_h = features(val_all)

    class FusionWindows:
        def __len__(self):
            return fusion_set["q"].shape[0]

        def batch(self, picks):
            idx = torch.tensor(picks)
            return {k: v[idx] for k, v in fusion_set.items()}

    def fusion_step(b):
        res = fusion(b["q"], b["h"], b["cam_global"])
        return losses.fusion_loss(res, b["gt_residual"], b["weight"])[0]

    def fusion_error():
        with torch.no_grad():
            res = fusion(val_q, val_h, val_all["cam_global"])
            return (res[..., :3] - val_all["gt_residual"][..., :3]).norm(dim=-1).mean().item()

    def fusion_val():
        err = fusion_error()
        cam = val_all["gt_residual"][..., :3].norm(dim=-1).mean().item()
        return f"validation per-frame error {err:.4f} mm refined vs {cam:.4f} mm Dual-Cam ({err / cam:.3f}x)"

    keep = (fusion_error, lambda: {k: v.clone() for k, v in fusion.state_dict().items()}, fusion.load_state_dict)
    t_fusion = train_stage("fusion", list(fusion.parameters()), fusion_step, FusionWindows(), args.fusion_epochs, 64, 1e-3, gen, fusion_val, keep)
    report["train_seconds"] = {"camera": round(t_cam), "us": round(t_us), "fusion": round(t_fusion), "total": round(t_cam + t_us + t_fusion)}
    report["validation"] = {"camera": cam_val(), "us": us_val(), "fusion": fusion_val()}

    # Export: the per-frame encoder and frame context, and the window model.
    os.makedirs(args.out, exist_ok=True)
    window = RefineWindow(camera, us, fusion).eval()
    encoder.eval()
    paths = {name: {p: os.path.join(args.out, f"{name}.{p}.onnx") for p in ("f32", "int8")} for name in export.GRAPHS}
    sample = val_w.batch([len(val_w) // 2])

    def window_feeds(b):
        with torch.no_grad():
            frames = b["us"][0]
            tokens = encoder(frames.reshape(-1, 1, US_SIDE, US_SIDE))
            triple = tokens[0:3].unsqueeze(0)
            feats = frame_features(b["us"])
        return (
            {"us": frames[2:3].unsqueeze(1).numpy()},
            {"tokens": triple.numpy()},
            {"us_features": feats.numpy(), "cam_left": b["cam_left"].numpy(), "cam_right": b["cam_right"].numpy(), "cam_global": b["cam_global"].numpy()},
        )

    enc_feed, frame_feed, win_feed = window_feeds(sample)
    modules = {"us_encoder": encoder, "us_frame": frame_net, "refine_window": window}
    feeds = {"us_encoder": enc_feed, "us_frame": frame_feed, "refine_window": win_feed}
    for name, (inputs, outputs) in export.GRAPHS.items():
        args_t = tuple(torch.from_numpy(feeds[name][k]) for k in inputs)
        export.export(modules[name], args_t, paths[name]["f32"], inputs, outputs)

    # int8, calibrated on held-out windows.
    calib = [window_feeds(val_w.batch([i])) for i in range(0, len(val_w), max(1, len(val_w) // 64))]
    quantized = {}
    filters = {"us_encoder": None, "us_frame": None, "refine_window": lambda name: name.startswith("/us/")}
    for k, name in enumerate(export.GRAPHS):
        quantized[name] = export.quantize(paths[name]["f32"], paths[name]["int8"], [c[k] for c in calib], node_filter=filters[name])
    log(f"quantized nodes: {quantized}")

    # onnxruntime against torch, and the stored vectors for the Rust tests.
    vec_dir = os.path.join(args.out, "testdata")
    report["onnxruntime_vs_torch_max_abs"] = {}
    for name, (inputs, outputs) in export.GRAPHS.items():
        args_t = tuple(torch.from_numpy(feeds[name][k]) for k in inputs)
        with torch.no_grad():
            ref = modules[name](*args_t)
        ref = [r.numpy() for r in (ref if isinstance(ref, tuple) else (ref,))]
        got = export.run_ort(paths[name]["f32"], feeds[name])
        report["onnxruntime_vs_torch_max_abs"][name] = max(float(np.abs(a - b).max()) for a, b in zip(got, ref))
        export.save_vectors(vec_dir, name, feeds[name], got, outputs)
    report["parameters_bytes"] = {
        "camera": parameter_bytes(camera),
        "us_encoder": parameter_bytes(encoder),
        "us_frame": parameter_bytes(frame_net),
        "us_branch": parameter_bytes(us),
        "fusion": parameter_bytes(fusion),
    }
    report["quantized_nodes"] = quantized
    feats = torch.from_numpy(win_feed["us_features"])
    with torch.no_grad():
        q_cam = camera(sample["cam_left"], sample["cam_right"])[0]
        h_us = us(feats)[0]
    report["macs"] = {
        "us_encoder_per_frame": count_macs(encoder, (torch.from_numpy(enc_feed["us"]),)),
        "us_frame_per_frame": count_macs(frame_net, (torch.from_numpy(frame_feed["tokens"]),)),
        "camera_per_window": count_macs(camera, (sample["cam_left"], sample["cam_right"])),
        "us_branch_per_window": count_macs(us, (feats,)),
        "fusion_per_window": count_macs(fusion, (q_cam, h_us, sample["cam_global"])),
    }
    report["files_bytes"] = {os.path.basename(p): os.path.getsize(p) for g in paths.values() for p in g.values()}
    report["window"] = WINDOW
    report["us_side"] = US_SIDE
    report["seed"] = args.seed
    with open(os.path.join(args.out, "training_report.json"), "w") as f:
        json.dump(report, f, indent=1)
    # The PyTorch weights stay with the data: the edge needs only the ONNX files.
    weights = {"camera": camera, "encoder": encoder, "us_frame": frame_net, "us": us, "fusion": fusion}
    torch.save({k: m.state_dict() for k, m in weights.items()}, os.path.join(args.data, "weights.pt"))
    log(f"wrote {args.out}: {json.dumps(report['files_bytes'])}; training {report['train_seconds']['total']} s")


if __name__ == "__main__":
    main()
