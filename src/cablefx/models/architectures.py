"""The ``nn.Module`` architectures, and the wrapper that carries normalization in the graph.

The core networks see standardized inputs and produce standardized outputs; ``WrenchNet``
puts the training statistics around them so that one module maps raw features to the
scaled wrench [F, a·T] the loss is computed on, and ``PhysicalWrench`` divides the torque
back by a. Both wrappers keep the statistics as non-persistent buffers: they are saved in
``config.json``, the state dict holds only learned weights (and batch-norm running stats).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import nn


def count_parameter_layers(module: nn.Module) -> int:
    """Convolutions, fully connected and LSTM layers (batch norm not counted, as in ResNet).

    A bidirectional LSTM of L layers counts L.
    """
    n = 0
    for m in module.modules():
        if isinstance(m, nn.Conv2d | nn.Linear):
            n += 1
        elif isinstance(m, nn.LSTM):
            n += m.num_layers
    return n


class MLPNet(nn.Module):
    """Fully connected: len(hidden) hidden layers with ELU, then a 6-unit output.

    Input (N, D) or any (N, ...) (flattened); output (N, 6).
    """

    def __init__(self, in_features: int, hidden: Sequence[int], batch_norm: bool = False):
        super().__init__()
        layers: list[nn.Module] = [nn.Flatten()]
        width = in_features
        for h in hidden:
            layers.append(nn.Linear(width, h))
            if batch_norm:
                layers.append(nn.BatchNorm1d(h))
            layers.append(nn.ELU())
            width = h
        layers.append(nn.Linear(width, 6))
        self.layers = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.layers(x)


def _conv_bn(c_in: int, c_out: int, kernel: int) -> list[nn.Module]:
    # No conv bias: batch norm right after would cancel it.
    return [
        nn.Conv2d(c_in, c_out, kernel, padding=kernel // 2, bias=False),
        nn.BatchNorm2d(c_out),
    ]


class CNNNet(nn.Module):
    """Plain CNN: len(channels) conv–BN–ELU layers ('same' padding), flatten, 6-unit output.

    Input (N, C, H, W); output (N, 6).
    """

    def __init__(
        self,
        in_channels: int,
        height: int,
        width: int,
        channels: Sequence[int],
        kernel_size: int = 3,
    ):
        super().__init__()
        layers: list[nn.Module] = []
        c = in_channels
        for c_out in channels:
            layers += [*_conv_bn(c, c_out, kernel_size), nn.ELU()]
            c = c_out
        self.features = nn.Sequential(*layers)
        self.head = nn.Sequential(nn.Flatten(), nn.Linear(c * height * width, 6))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(x))


class BiLSTMNet(nn.Module):
    """Bi-directional LSTM over the feature points, then a small fully connected head.

    Input (N, S, F) (S points, F channels); output (N, 6). The head reads the forward
    direction's last state and the backward direction's first one, i.e. both directions
    after they have seen the whole cable.
    """

    def __init__(self, n_features: int, hidden_size: int, num_layers: int, head: int):
        super().__init__()
        self.hidden_size = hidden_size
        self.lstm = nn.LSTM(
            n_features, hidden_size, num_layers=num_layers, batch_first=True, bidirectional=True
        )
        self.head = nn.Sequential(nn.Linear(2 * hidden_size, head), nn.ELU(), nn.Linear(head, 6))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out, _ = self.lstm(x)
        h = self.hidden_size
        both = torch.cat([out[:, -1, :h], out[:, 0, h:]], dim=1)
        return self.head(both)


class ResidualBlock(nn.Module):
    """Two 3×3 conv–BN layers with an identity shortcut, ELU after the sum (ResNet basic)."""

    def __init__(self, channels: int, kernel_size: int = 3):
        super().__init__()
        self.body = nn.Sequential(
            *_conv_bn(channels, channels, kernel_size),
            nn.ELU(),
            *_conv_bn(channels, channels, kernel_size),
        )
        self.act = nn.ELU()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(x + self.body(x))


class RCENNet(nn.Module):
    """Residual cable effect network (paper Fig. 5).

    Layout (parameter layers, default ``n_blocks=4`` gives 11): a 3×3 stem convolution,
    ``n_blocks`` residual blocks of two 3×3 convolutions, a ``fc``-unit fully connected
    layer and the 6-unit output. Batch norm after every hidden layer, ELU everywhere but
    the output. The map is flattened, not pooled: the helix position of a cell says which
    part of the cable it describes. ``dropout`` > 0 adds dropout before the output layer.

    Input (N, C, H, W); output (N, 6).
    """

    def __init__(
        self,
        in_channels: int,
        height: int,
        width: int,
        channels: int = 64,
        n_blocks: int = 4,
        fc: int = 256,
        dropout: float = 0.0,
    ):
        super().__init__()
        self.stem = nn.Sequential(*_conv_bn(in_channels, channels, 3), nn.ELU())
        self.blocks = nn.Sequential(*[ResidualBlock(channels) for _ in range(n_blocks)])
        head: list[nn.Module] = [
            nn.Flatten(),
            nn.Linear(channels * height * width, fc, bias=False),
            nn.BatchNorm1d(fc),
            nn.ELU(),
        ]
        # Only a real dropout gets a slot: without one the output layer stays ``head.4``, the
        # key under which weights saved before dropout existed load unchanged.
        if dropout > 0:
            head.append(nn.Dropout(dropout))
        self.head = nn.Sequential(*head, nn.Linear(fc, 6))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.blocks(self.stem(x)))


class WrenchNet(nn.Module):
    """Raw features → scaled wrench [F, a·T]: ``core((x − μx)/σx)·σy + μy``.

    Parameters
    ----------
    core : nn.Module
        Standardized input (N, *input_shape) → standardized output (N, 6).
    x_mean, x_std : ndarray, shape input_shape
        Training input statistics (σ already floored, never 0).
    y_mean, y_std : ndarray, shape (6,)
        Statistics of the scaled training target [F, a·T].
    a : float
        Torque scale, 1/m.
    """

    def __init__(
        self,
        core: nn.Module,
        x_mean: np.ndarray,
        x_std: np.ndarray,
        y_mean: np.ndarray,
        y_std: np.ndarray,
        a: float,
    ):
        super().__init__()
        self.core = core

        def buf(name: str, v: np.ndarray) -> None:
            t = torch.as_tensor(np.asarray(v, dtype=np.float32))[None]
            self.register_buffer(name, t, persistent=False)

        buf("x_mean", x_mean)
        buf("x_inv_std", 1.0 / np.asarray(x_std, dtype=np.float64))
        buf("y_mean", y_mean)
        buf("y_std", y_std)
        buf("unscale", np.array([1.0, 1.0, 1.0, 1.0 / a, 1.0 / a, 1.0 / a]))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.core((x - self.x_mean) * self.x_inv_std) * self.y_std + self.y_mean


class PhysicalWrench(nn.Module):
    """Raw features → wrench in N and N·m; what ``predict`` and the ONNX graph compute."""

    def __init__(self, net: WrenchNet):
        super().__init__()
        self.net = net

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x) * self.net.unscale
