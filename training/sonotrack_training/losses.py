"""The paper's losses: multi-scale pose loss with learnable uncertainty weights, correlation loss,
triplet loss on temporal features, and the fusion loss on refined poses."""

import torch
from torch import nn

from . import se3

HORIZONS = (1, 2, 4, 8, 15)


def huber(r, delta):
    return torch.where(r <= delta, 0.5 * r * r, delta * (r - 0.5 * delta))


def compose_horizon(rt, k):
    """All k-step compositions of a motion sequence (R (B, M, 3, 3), t (B, M, 3)) -> (B, M - k + 1)."""
    r, t = rt
    acc = (r[:, : r.shape[1] - k + 1], t[:, : t.shape[1] - k + 1])
    for j in range(1, k):
        acc = se3.compose(acc, (r[:, j : r.shape[1] - k + 1 + j], t[:, j : t.shape[1] - k + 1 + j]))
    return acc


class MultiScalePoseLoss(nn.Module):
    """sum_k w_k L_pose^(k) / sum_k w_k with w_k = 1/sqrt(k), L_pose^(k) = exp(-s_t) L_t + s_t +
    exp(-s_r) L_r + s_r; Huber on the translation error norm (mm), geodesic angle (deg)."""

    def __init__(self, delta_mm=1.0):
        super().__init__()
        self.s_t = nn.Parameter(torch.zeros(()))
        self.s_r = nn.Parameter(torch.zeros(()))
        self.delta = delta_mm

    def forward(self, pred, gt):
        p, g = se3.to_rt(pred), se3.to_rt(gt)
        total, wsum = 0.0, 0.0
        for k in HORIZONS:
            if k > pred.shape[1]:
                continue
            pk, gk = compose_horizon(p, k), compose_horizon(g, k)
            lt = huber((pk[1] - gk[1]).norm(dim=-1), self.delta).mean()
            lr = se3.geodesic_deg(gk[0], pk[0]).mean()
            w = k**-0.5
            total = total + w * (torch.exp(-self.s_t) * lt + self.s_t + torch.exp(-self.s_r) * lr + self.s_r)
            wsum += w
        return total / wsum


def correlation_loss(pred, gt, scale):
    p = (pred / scale).flatten(1)
    g = (gt / scale).flatten(1)
    return (1.0 - nn.functional.cosine_similarity(p, g, dim=1, eps=1e-8)).mean()


def triplet_loss(features, targets, scale, margin=0.2):
    """For each anchor, the positive is its nearest window in normalised pose space and the
    negative its farthest; features are compared L2-normalised."""
    b = features.shape[0]
    if b < 3:
        return features.sum() * 0.0
    y = (targets / scale).flatten(1)
    h = nn.functional.normalize(features.flatten(1), dim=1)
    dy = torch.cdist(y, y)
    dy = dy + torch.eye(b, device=dy.device) * 1e9
    pos = dy.argmin(1)
    dy = dy - torch.eye(b, device=dy.device) * 2e9
    neg = dy.argmax(1)
    dh = torch.cdist(h, h)
    idx = torch.arange(b)
    return torch.relu(dh[idx, pos] - dh[idx, neg] + margin).mean()


def fusion_loss(residual, gt_residual, weight=None, lambda_rot=1.0, lambda_res=1e-3, delta_mm=0.01):
    """Refined-pose error T_gt^-1 T_cam T_res: with T_gt = T_cam exp(gt_residual) this is the
    residual's own error; plus the residual norm. The Huber loss is divided by its delta, so
    beyond a hundredth of a millimetre it is the error in mm, on the footing of the geodesic
    angle in degrees (errors here are hundredths of both). `weight` (batch x window, optional)
    weighs each frame's pose error; it is normalised to mean 1."""
    p, g = se3.to_rt(residual), se3.to_rt(gt_residual)
    w = torch.ones(residual.shape[:-1]) if weight is None else weight / weight.mean()
    lt = (huber((p[1] - g[1]).norm(dim=-1), delta_mm) * w).mean() / delta_mm
    lr = (se3.geodesic_deg(g[0], p[0]) * w).mean()
    return lt + lambda_rot * lr + lambda_res * (residual * residual).sum(-1).mean(), lt, lr
