"""PopArt output layer (spec 3.6): a linear value head that keeps its un-normalised output
unchanged when the running target statistics move."""

from __future__ import annotations

import torch
from torch import nn


class PopArt(nn.Module):
    """Linear ``d -> 1`` with running mean / second moment of the targets (debiased, beta=0.99999)."""

    def __init__(self, d_in: int, beta: float = 0.99999, enabled: bool = True):
        super().__init__()
        self.linear = nn.Linear(d_in, 1)  # PyTorch default init, as the reference
        self.beta = beta
        self.enabled = enabled
        self.register_buffer("mu_run", torch.zeros((), dtype=torch.float64))
        self.register_buffer("nu_run", torch.zeros((), dtype=torch.float64))
        self.register_buffer("debias", torch.zeros((), dtype=torch.float64))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.linear(x).squeeze(-1)

    def stats(self) -> tuple[torch.Tensor, torch.Tensor]:
        """``(mu, sigma)``; identity ``(0, 1)`` when PopArt is off."""
        if not self.enabled:
            return self.mu_run.new_zeros(()), self.mu_run.new_ones(())  # on the statistics' device
        w = self.debias.clamp(min=1e-5)
        mu, nu = self.mu_run / w, self.nu_run / w
        return mu, (nu - mu * mu).clamp(min=1e-2).sqrt()

    @torch.no_grad()
    def update(self, targets: torch.Tensor) -> None:
        """Fold a batch of raw targets into the statistics and rescale the layer (no-op when off)."""
        if not self.enabled:
            return
        if targets.numel() == 0:
            raise ValueError("PopArt.update got an empty batch of targets")
        g = targets.detach().to(torch.float64).reshape(-1)
        mu_old, sigma_old = self.stats()
        b = self.beta
        self.mu_run.mul_(b).add_((1 - b) * g.mean())
        self.nu_run.mul_(b).add_((1 - b) * (g * g).mean())
        self.debias.mul_(b).add_(1 - b)
        mu, sigma = self.stats()
        w = self.linear.weight.to(torch.float64)
        bias = self.linear.bias.to(torch.float64)
        self.linear.weight.copy_(w * sigma_old / sigma)
        self.linear.bias.copy_((sigma_old * bias + mu_old - mu) / sigma)

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        mu, sigma = self.stats()
        return ((x.to(torch.float64) - mu) / sigma).to(x.dtype)

    def denormalize(self, y: torch.Tensor) -> torch.Tensor:
        mu, sigma = self.stats()
        return (y.to(torch.float64) * sigma + mu).to(y.dtype)
