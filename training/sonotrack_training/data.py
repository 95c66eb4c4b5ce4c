"""Windows from `sonotrack-edge refine-dataset` folders, with the paper's augmentations: sweep
reversal and a window-consistent patch cutout (20 % of a 16 x 16 grid of patches), and the
windows the edge runs where a stream begins (`start_of_segment`)."""

import os

import numpy as np
import torch

from . import se3

FIELDS = ("cam_left", "cam_right", "cam_global", "gt_motion", "gt_global", "gt_residual")


class Session:
    def __init__(self, folder):
        self.folder = folder
        self.name = os.path.basename(os.path.normpath(folder))
        self.us = torch.from_numpy(np.load(os.path.join(folder, "us.npy")))
        self.sequence = np.load(os.path.join(folder, "us_sequence.npy"))
        self.start = torch.from_numpy(np.load(os.path.join(folder, "window_start.npy")))
        for f in FIELDS:
            setattr(self, f, torch.from_numpy(np.load(os.path.join(folder, f + ".npy"))))

    def __len__(self):
        return len(self.start)


def load(folders):
    sessions = []
    for f in folders:
        for need in ("us.npy", "us_sequence.npy", "window_start.npy") + tuple(x + ".npy" for x in FIELDS):
            if not os.path.exists(os.path.join(f, need)):
                raise SystemExit(f"{f}: missing {need}; write it with sonotrack-edge refine-dataset SESSION --out DIR")
        sessions.append(Session(f))
    return sessions


class Windows:
    """All windows of some sessions, batched."""

    def __init__(self, sessions):
        self.sessions = sessions
        self.index = [(s, w) for s, sess in enumerate(sessions) for w in range(len(sess))]

    def __len__(self):
        return len(self.index)

    def batch(self, picks, with_us=True):
        """Each window's frames with two frames of context either side, `us` (B, 20, 64, 64):
        frames s-2 .. s+17, where a context frame that is not the true neighbour (a dropped
        frame, or the end of the recording) repeats the frame next to it, as the edge does."""
        out = {f: [] for f in FIELDS}
        out["us"] = []
        for i in picks:
            s, w = self.index[i]
            sess = self.sessions[s]
            st = int(sess.start[w])
            idx = list(range(st, st + 16))
            for side, step in ((0, -1), (1, 1)):
                for _ in range(2):
                    edge = idx[0] if side == 0 else idx[-1]
                    n = edge + step
                    ok = 0 <= n < len(sess.sequence) and sess.sequence[n] == sess.sequence[edge] + step
                    if side == 0:
                        idx.insert(0, n if ok else edge)
                    else:
                        idx.append(n if ok else edge)
            if with_us:
                out["us"].append(sess.us[idx])
            for f in FIELDS:
                out[f].append(getattr(sess, f)[w])
        return {k: torch.stack(v) for k, v in out.items() if v}


def _reverse_motion(m):
    """Motions (B, L, 6) of a sequence to those of the reversed sequence: reversed and inverted."""
    r, t = se3.inverse(se3.to_rt(m.flip(1)))
    return se3.from_rt(r, t)


def reverse(batch, mask):
    """Sweep reversal of the windows where `mask`: the same frames in the opposite order."""
    if not mask.any():
        return batch
    b = {k: v.clone() for k, v in batch.items()}
    sel = mask.nonzero()[:, 0]
    if "us" in b:
        b["us"][sel] = batch["us"][sel].flip(1)  # the context frames swap ends with it
    for f in ("cam_left", "cam_right"):
        m = batch[f][sel]
        rev = _reverse_motion(m[:, 1:])
        b[f][sel] = torch.cat([torch.zeros_like(m[:, :1]), rev], 1)
    b["gt_motion"][sel] = _reverse_motion(batch["gt_motion"][sel])
    for f in ("cam_global", "gt_global"):
        g = se3.to_rt(batch[f][sel].flip(1))
        first = se3.inverse((g[0][:, :1], g[1][:, :1]))
        r, t = se3.compose((first[0].expand_as(g[0]), first[1].expand_as(g[1])), g)
        b[f][sel] = se3.from_rt(r, t)
    b["gt_residual"][sel] = batch["gt_residual"][sel].flip(1)
    return b


def start_of_segment(fields, pad):
    """What the edge runs in the first frames of a stream (or after a gap): the window ending
    16 - pad frames into it, as if the probe had rested at the stream's first frame for `pad`
    (B,) frames before it. `fields` holds per-position tensors (B, 16, ...) of real windows
    that begin at the stream's first frame: camera motions (zero into a rested frame), poses
    relative to the first frame, residuals, per-frame US features."""
    # Position j shows frame max(0, j - pad) of the real window.
    idx = (torch.arange(16)[None, :] - pad[:, None]).clamp_min(0)
    out = {}
    for k, v in fields.items():
        g = idx.reshape(*idx.shape, *([1] * (v.dim() - 2))).expand(-1, -1, *v.shape[2:])
        out[k] = torch.gather(v, 1, g)
        if k in ("cam_left", "cam_right"):
            rested = (torch.arange(16)[None, :] <= pad[:, None]).reshape(*idx.shape, *([1] * (v.dim() - 2)))
            out[k] = torch.where(rested, torch.zeros_like(out[k]), out[k])
    return out


def cutout(us, mask, fraction=0.2, grid=16, generator=None):
    """Zero the same `fraction` of a grid x grid patch layout in every frame of the windows where `mask`."""
    b, n, h, w = us.shape
    out = us.clone()
    ph, pw = h // grid, w // grid
    for i in mask.nonzero()[:, 0].tolist():
        keep = torch.rand(grid * grid, generator=generator) >= fraction
        m = keep.reshape(grid, grid).repeat_interleave(ph, 0).repeat_interleave(pw, 1).to(us.dtype)
        out[i] = us[i] * m
    return out
