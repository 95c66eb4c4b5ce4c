"""Pose 6-vectors [x, y, z (mm), rx, ry, rz (deg, rotation vector)] as rotation matrices and
translations, batched over leading dimensions, as the edge defines them (refine::inputs)."""

import math

import torch

DEG = math.pi / 180.0


def rotvec_to_matrix(r):
    """Rodrigues: rotation vectors (..., 3) in radians to matrices (..., 3, 3)."""
    theta2 = (r * r).sum(-1, keepdim=True)
    theta = torch.sqrt(theta2 + 1e-20)
    small = theta2 < 1e-12
    a = torch.where(small, 1.0 - theta2 / 6.0, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta2 / 24.0, (1.0 - torch.cos(theta)) / (theta2 + 1e-30))
    zero = torch.zeros_like(r[..., 0])
    k = torch.stack(
        [zero, -r[..., 2], r[..., 1], r[..., 2], zero, -r[..., 0], -r[..., 1], r[..., 0], zero], dim=-1
    ).reshape(*r.shape[:-1], 3, 3)
    eye = torch.eye(3, dtype=r.dtype, device=r.device).expand_as(k)
    return eye + a[..., None] * k + b[..., None] * (k @ k)


def to_rt(v):
    """6-vectors (..., 6) to (R (..., 3, 3), t (..., 3))."""
    return rotvec_to_matrix(v[..., 3:] * DEG), v[..., :3]


def matrix_to_rotvec(m):
    """Rotation matrices to rotation vectors (radians), for angles below pi."""
    cos = ((m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2] - 1.0) / 2.0).clamp(-1.0, 1.0)
    w = torch.stack([m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]], -1) / 2.0
    sin = w.norm(dim=-1)
    angle = torch.atan2(sin, cos)
    scale = torch.where(sin < 1e-9, torch.ones_like(sin), angle / sin.clamp_min(1e-12))
    return w * scale[..., None]


def from_rt(rot, t):
    return torch.cat([t, matrix_to_rotvec(rot) / DEG], -1)


def compose(a, b):
    """(Ra, ta) * (Rb, tb)."""
    return a[0] @ b[0], (a[0] @ b[1][..., None])[..., 0] + a[1]


def inverse(a):
    rt = a[0].transpose(-1, -2)
    return rt, -(rt @ a[1][..., None])[..., 0]


def geodesic_deg(ra, rb):
    """The geodesic angle (deg) between rotations: atan2(|vee(Re - Re^T)|/2, (tr Re - 1)/2), Re = Ra^T Rb."""
    re = ra.transpose(-1, -2) @ rb
    w = torch.stack([re[..., 2, 1] - re[..., 1, 2], re[..., 0, 2] - re[..., 2, 0], re[..., 1, 0] - re[..., 0, 1]], -1)
    a = 0.5 * torch.sqrt((w * w).sum(-1) + 1e-18)
    b = (re[..., 0, 0] + re[..., 1, 1] + re[..., 2, 2] - 1.0) / 2.0
    return torch.atan2(a, b) / DEG
