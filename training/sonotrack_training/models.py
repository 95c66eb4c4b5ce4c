"""The three networks of the paper, sized for the edge.

- `CameraBranch`: per-view relative-motion sequences (a zero vector first) through a shared MLP
  and a shared Bi-GRU, the two views fused by an MLP into frame-wise features and relative poses.
- `UsEncoder` + `UsFrame` + `UsBranch`: a per-frame 2-D CNN in place of the paper's 3-D
  ResNet-18, then per frame the motion-aware token-context block (cross-frame attention at lags 1
  and 2 with learnable lag weights, cosine-dissimilarity-weighted differential features), a
  spatial Transformer with a CLS token and attention pooling with K queries; both run once per
  frame on the edge and every window containing the frame reuses them. Per window, a temporal
  Transformer, pooling and a pose head.
- `Fusion`: camera features as queries, US features as keys and values through 4 pre-LN
  cross-attention blocks, the camera pose sequence (with its frame-to-frame steps) embedded and
  concatenated, a Bi-GRU and a residual head whose last layer starts at zero.

Attention is written out (Linear, MatMul, Softmax) so the ONNX graph has only standard ops that
tract loads and onnxruntime quantizes. Inputs and outputs are in mm and degrees; each module
normalises with constants measured on the training set (buffers, exported with the graph).
"""

import math

import torch
from torch import nn

WINDOW = 16
US_SIDE = 64


class Attention(nn.Module):
    def __init__(self, dim, heads, kv_dim=None):
        super().__init__()
        kv_dim = kv_dim or dim
        self.heads, self.head_dim = heads, dim // heads
        self.q = nn.Linear(dim, dim)
        self.k = nn.Linear(kv_dim, dim)
        self.v = nn.Linear(kv_dim, dim)
        self.out = nn.Linear(dim, dim)

    def forward(self, x, kv):
        # x (..., Lq, dim), kv (..., Lk, kv_dim); leading dims are kept as they are.
        lead = x.shape[:-2]
        lq, lk = x.shape[-2], kv.shape[-2]
        h, d = self.heads, self.head_dim
        q = self.q(x).reshape(*lead, lq, h, d).transpose(-2, -3)
        k = self.k(kv).reshape(*lead, lk, h, d).transpose(-2, -3)
        v = self.v(kv).reshape(*lead, lk, h, d).transpose(-2, -3)
        a = torch.softmax((q @ k.transpose(-1, -2)) * (1.0 / math.sqrt(d)), dim=-1)
        y = (a @ v).transpose(-2, -3).reshape(*lead, lq, h * d)
        return self.out(y)


class Block(nn.Module):
    """Pre-LayerNorm Transformer block; with `cross`, queries attend to a second sequence."""

    def __init__(self, dim, heads, ffn=2):
        super().__init__()
        self.ln_q = nn.LayerNorm(dim)
        self.ln_kv = nn.LayerNorm(dim)
        self.attn = Attention(dim, heads)
        self.ln_f = nn.LayerNorm(dim)
        self.ffn = nn.Sequential(nn.Linear(dim, ffn * dim), nn.GELU(approximate="tanh"), nn.Linear(ffn * dim, dim))

    def forward(self, x, kv=None):
        q = self.ln_q(x)
        kv = q if kv is None else self.ln_kv(kv)
        x = x + self.attn(q, kv)
        return x + self.ffn(self.ln_f(x))


class Scale(nn.Module):
    """Per-channel normalisation by constants measured on the training data."""

    def __init__(self, n=6):
        super().__init__()
        self.register_buffer("scale", torch.ones(n))

    def forward(self, x):
        return x / self.scale


class CameraBranch(nn.Module):
    def __init__(self, hidden=64):
        super().__init__()
        self.norm = Scale()
        self.motion_scale = Scale()
        self.embed = nn.Sequential(nn.Linear(6, hidden), nn.GELU(approximate="tanh"), nn.Linear(hidden, hidden))
        self.gru = nn.GRU(hidden, hidden, batch_first=True, bidirectional=True)
        self.fuse = nn.Sequential(nn.Linear(4 * hidden, 2 * hidden), nn.GELU(approximate="tanh"), nn.Linear(2 * hidden, hidden))
        self.head = nn.Linear(hidden, 6)
        self.hidden = hidden

    def forward(self, cam_left, cam_right):
        """(B, 16, 6) each -> features (B, 16, H), motion (B, 15, 6) in mm / deg."""
        # Both views through the shared layers as one batch: one recurrent pass on the edge.
        b = cam_left.shape[0]
        y, _ = self.gru(self.embed(self.norm(torch.cat([cam_left, cam_right], 0))))
        q = self.fuse(torch.cat([y[:b], y[b:]], -1))
        motion = self.head(q[:, 1:]) * self.motion_scale.scale
        return q, motion


class UsEncoder(nn.Module):
    """One B-mode frame (B, 1, 64, 64) in [0, 1] to P = 16 patch tokens of width D."""

    def __init__(self, width=32):
        super().__init__()
        c = [1, 8, 16, 32, width]
        layers = []
        for i in range(4):
            layers += [nn.Conv2d(c[i], c[i + 1], 3, stride=2, padding=1), nn.ReLU()]
        self.net = nn.Sequential(*layers)
        self.width = width

    def forward(self, us):
        f = self.net(us - 0.5)
        return f.flatten(2).transpose(1, 2)


class UsFrame(nn.Module):
    """The per-frame half of the US branch, run once per frame on the edge: the motion-aware
    token-context block on a frame's tokens and its two predecessors' (cross-frame attention at
    lags 1 and 2 with learnable lag weights; cosine-dissimilarity-weighted differential
    features with lag embeddings), the spatial Transformer with a CLS token, and attention
    pooling with K queries. (B, 3, P, D) tokens of frames n-2, n-1, n -> (B, K + 1, D)."""

    def __init__(self, width=32, heads=4, queries=2, patches=16):
        super().__init__()
        d = width
        self.cross = Attention(d, heads)
        self.lag_weight = nn.Parameter(torch.tensor([0.5, 0.5]))
        self.phi_att = nn.Sequential(nn.LayerNorm(d), nn.Linear(d, d))
        self.lag_embed = nn.Parameter(torch.zeros(2, d))
        self.cls = nn.Parameter(torch.zeros(1, 1, d))
        self.pos = nn.Parameter(torch.randn(patches + 3, d) * 0.02)
        self.spatial = Block(d, heads)
        self.pool_queries = nn.Parameter(torch.randn(1, queries, d) * 0.02)
        self.pool = Attention(d, heads)
        self.queries = queries

    def forward(self, tokens):
        b, _, p, d = tokens.shape
        x, x1, x2 = tokens[:, 2], tokens[:, 1], tokens[:, 0]
        w = torch.softmax(self.lag_weight, 0)
        # The predecessors' enhanced tokens are approximated by their raw tokens: each frame is
        # enhanced once, when it arrives, and only with what came before it.
        y = x + self.phi_att(w[0] * self.cross(x, x1) + w[1] * self.cross(x, x2))
        yn = y / (y.norm(dim=-1, keepdim=True) + 1e-6)
        lag_tokens = []
        for i, prev in enumerate((x1, x2)):
            pn = prev / (prev.norm(dim=-1, keepdim=True) + 1e-6)
            m = 1.0 - (yn * pn).sum(-1)  # (B, P)
            weights = torch.softmax(m * 10.0, dim=-1)
            lag_tokens.append((weights[..., None] * (prev - y)).sum(1) + self.lag_embed[i])
        seq = torch.cat([self.cls.expand(b, 1, d), y, torch.stack(lag_tokens, 1)], 1) + self.pos
        seq = self.spatial(seq)
        pooled = self.pool(self.pool_queries.expand(b, self.queries, d), seq[:, 1:])
        return torch.cat([seq[:, :1], pooled], 1)


class UsBranch(nn.Module):
    """The window half of the US branch: the temporal Transformer over the (K + 1) N frame
    features, pooling per frame and the pose head. (B, 16, K + 1, D) -> H_us (B, 16, D) and
    motion (B, 15, 6) in mm / deg."""

    def __init__(self, width=32, heads=4, queries=2):
        super().__init__()
        d = width
        self.time_pos = nn.Parameter(torch.randn(WINDOW, 1, d) * 0.02)
        self.temporal = nn.ModuleList([Block(d, heads)])
        self.ln = nn.LayerNorm(d)
        self.head = nn.Sequential(nn.Linear(d, d), nn.GELU(approximate="tanh"), nn.Linear(d, 6))
        self.motion_scale = Scale()
        self.queries = queries

    def forward(self, g):
        b, n, k, d = g.shape
        z = (g + self.time_pos).reshape(b, n * k, d)
        for blk in self.temporal:
            z = blk(z)
        h = self.ln(z).reshape(b, n, k, d).mean(2)
        motion = self.head(h[:, 1:]) * self.motion_scale.scale
        return h, motion


class Fusion(nn.Module):
    def __init__(self, hidden=64, us_width=32, heads=4, blocks=4):
        super().__init__()
        self.wq = nn.Linear(hidden, hidden)
        self.wu = nn.Linear(us_width, hidden)
        self.blocks = nn.ModuleList([Block(hidden, heads) for _ in range(blocks)])
        self.ln = nn.LayerNorm(hidden)
        self.global_norm = Scale()
        self.step_norm = Scale()
        self.phi_g = nn.Sequential(nn.Linear(12, hidden), nn.GELU(approximate="tanh"), nn.Linear(hidden, hidden))
        self.gru = nn.GRU(2 * hidden, hidden, batch_first=True, bidirectional=True)
        self.res = nn.Sequential(nn.Linear(2 * hidden, hidden), nn.GELU(approximate="tanh"), nn.Linear(hidden, 6))
        nn.init.zeros_(self.res[-1].weight)
        nn.init.zeros_(self.res[-1].bias)
        self.residual_scale = Scale()

    def forward(self, q_cam, h_us, cam_global):
        q = self.wq(q_cam)
        kv = self.wu(h_us)
        for blk in self.blocks:
            q = blk(q, kv)
        z = self.ln(q)
        # The pose sequence and its frame-to-frame steps: a step resolves the camera's jitter
        # (hundredths of a millimetre) far better than poses centimetres from the window's start.
        steps = torch.cat([torch.zeros_like(cam_global[:, :1]), cam_global[:, 1:] - cam_global[:, :-1]], 1)
        f = self.phi_g(torch.cat([self.global_norm(cam_global), self.step_norm(steps)], -1))
        y, _ = self.gru(torch.cat([f, z], -1))
        return self.res(y) * self.residual_scale.scale


class RefineWindow(nn.Module):
    """The edge's window model: tokens and camera inputs in; residuals and both branches' motion out."""

    def __init__(self, camera, us, fusion):
        super().__init__()
        self.camera, self.us, self.fusion = camera, us, fusion

    def forward(self, us_features, cam_left, cam_right, cam_global):
        q, cam_motion = self.camera(cam_left, cam_right)
        h, us_motion = self.us(us_features)
        return self.fusion(q, h, cam_global), cam_motion, us_motion


def parameter_bytes(module):
    return sum(p.numel() * p.element_size() for p in module.parameters())
