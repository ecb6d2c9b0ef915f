"""The one trainer every network shares: Adam(W), mini-batches, LR schedule, early stopping.

Runs on the CPU by default and on CUDA when asked or present (``device="auto"``). Launched
under ``torchrun`` (``WORLD_SIZE > 1``) it wraps the network in DistributedDataParallel and
shards each epoch with a DistributedSampler; callers do not change. Every rank then holds
the whole (in-memory) data set, computes the full validation loss itself, and so takes the
same early-stopping decisions as the others.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

from cablefx.config.errors import ConfigError

from .configuration import OptimizerSettings, non_negative

EVAL_CHUNK = 8192
#: Offset of the augmentation's generator seed from the run's seed.
AUG_SEED = 7_919
#: A per-batch augmentation: (X, y, generator) -> (X, y) (see ``train``).
Augment = Callable[[torch.Tensor, torch.Tensor, torch.Generator], tuple[torch.Tensor, torch.Tensor]]


@dataclass
class TrainConfig(OptimizerSettings):
    """The settings of one ``train`` call: ``OptimizerSettings`` and ``min_delta``.

    Parameters
    ----------
    min_delta : float
        Smallest validation-loss decrease that counts as an improvement.
    """

    min_delta: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        non_negative("min_delta", self.min_delta)


@dataclass
class TrainResult:
    """What ``train`` returns: the winning network (eval mode) and every run's record."""

    net: nn.Module
    best_run: int
    best_val_loss: float
    history: dict[str, list[float]]
    runs: list[dict] = field(default_factory=list)


def wrench_loss(
    pred: torch.Tensor, target: torch.Tensor, k: float, weight: torch.Tensor | None = None
) -> torch.Tensor:
    """Eq. 3 on scaled wrenches [F, a·T]: MSE + k·(1 − cos), averaged over samples.

    Parameters
    ----------
    pred, target : Tensor, shape (N, 6)
        Scaled wrenches (torques already multiplied by a), N.
    k : float
        Cosine weight.
    weight : Tensor, shape (N,), optional
        Per-sample weights; the mean becomes a weighted mean.

    Returns
    -------
    Tensor, scalar
    """
    per_sample = ((pred - target) ** 2).mean(dim=1)
    if k:
        per_sample = per_sample + k * (1.0 - nn.functional.cosine_similarity(pred, target, dim=1))
    if weight is None:
        return per_sample.mean()
    return (per_sample * weight).sum() / weight.sum()


def lr_factor(cfg: TrainConfig, step: int, total_steps: int) -> float:
    """Multiplier of ``cfg.lr`` at optimizer step ``step`` of ``total_steps`` (per-step schedules).

    ``constant`` and ``plateau`` return 1 (``plateau`` acts per epoch, see ``train``).
    """
    if cfg.lr_schedule in ("constant", "plateau"):
        return 1.0
    floor = cfg.min_lr_ratio
    warm = int(round(cfg.warmup * total_steps)) if cfg.lr_schedule == "onecycle" else 0
    if step < warm:
        # Start at 1/25 of the peak, as torch's OneCycleLR does.
        return 0.04 + 0.96 * step / warm
    frac = min(1.0, (step - warm) / max(total_steps - warm, 1))
    return floor + (1.0 - floor) * 0.5 * (1.0 + math.cos(math.pi * frac))


def _make_optimizer(cfg: TrainConfig, params) -> torch.optim.Optimizer:
    kind = torch.optim.AdamW if cfg.optimizer == "adamw" else torch.optim.Adam
    return kind(params, lr=cfg.lr, weight_decay=cfg.weight_decay)


def resolve_device(device: str) -> torch.device:
    """``"auto"`` → the local CUDA device when there is one (per rank under DDP), else CPU."""
    if device == "auto":
        if torch.cuda.is_available():
            return torch.device("cuda", int(os.environ.get("LOCAL_RANK", 0)))
        return torch.device("cpu")
    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError) as exc:
        raise ConfigError(f"device {device!r} is not a torch device: {exc}") from exc
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"device {device!r} asked for but CUDA is not available")
    return dev


def _distributed(device: torch.device) -> tuple[int, int]:
    """(world size, rank), initialising the process group when torchrun asked for one."""
    world = int(os.environ.get("WORLD_SIZE", 1))
    if world <= 1:
        return 1, 0
    import torch.distributed as dist

    if not dist.is_initialized():
        dist.init_process_group(backend="nccl" if device.type == "cuda" else "gloo")
    return dist.get_world_size(), dist.get_rank()


@torch.no_grad()
def evaluate_loss(net: nn.Module, X: torch.Tensor, y: torch.Tensor, k: float) -> float:
    """Mean loss of ``net`` in eval mode over (X, y), in chunks."""
    was_training = net.training
    net.eval()
    total = 0.0
    for i in range(0, X.shape[0], EVAL_CHUNK):
        xb, yb = X[i : i + EVAL_CHUNK], y[i : i + EVAL_CHUNK]
        total += float(wrench_loss(net(xb), yb, k)) * xb.shape[0]
    net.train(was_training)
    return total / X.shape[0]


@dataclass
class _Data:
    """The training and validation tensors on the training device."""

    X: torch.Tensor
    y: torch.Tensor
    w: torch.Tensor | None
    X_val: torch.Tensor
    y_val: torch.Tensor


@dataclass
class _RunResult:
    """One run's record, and its best checkpoint (None when no epoch finished finite)."""

    best_val_loss: float
    best_epoch: int
    state: dict | None
    history: dict[str, list[float]]


def train(
    build: Callable[[], nn.Module],
    X: np.ndarray,
    y: np.ndarray,
    X_val: np.ndarray,
    y_val: np.ndarray,
    cfg: TrainConfig,
    sample_weight: np.ndarray | None = None,
    augment: Augment | None = None,
) -> TrainResult:
    """Train ``cfg.n_runs`` freshly built networks and keep the best validation checkpoint.

    Parameters
    ----------
    build : callable
        Returns a new network (raw X → scaled wrench); called once per run after seeding.
    X, X_val : ndarray, shape (N, ...), (M, ...)
        Features as the network takes them.
    y, y_val : ndarray, shape (N, 6), (M, 6)
        Scaled targets [F, a·T], N.
    cfg : TrainConfig
    sample_weight : ndarray, shape (N,), optional
    augment : callable, optional
        ``augment(X_batch, y_batch, generator) -> (X_batch, y_batch)``, applied to every
        training mini-batch (not to the validation set), e.g.
        :class:`~cablefx.models.augment.YawAugment`; ``generator`` is a CPU
        ``torch.Generator`` seeded from the run's seed, so a run is reproducible.

    Returns
    -------
    TrainResult
        ``net`` is the winning network on ``cfg.device`` in eval mode; ``history`` its
        per-epoch ``train_loss`` (running mean over the epoch's batches, train mode) and
        ``val_loss`` (eval mode); ``runs`` one summary per run.
    """
    device = resolve_device(cfg.device)
    world, rank = _distributed(device)

    def to_t(a: np.ndarray | None) -> torch.Tensor | None:
        return None if a is None else torch.as_tensor(a, dtype=torch.float32, device=device)

    data = _Data(to_t(X), to_t(y), to_t(sample_weight), to_t(X_val), to_t(y_val))
    best: tuple[float, int, dict | None, dict] = (math.inf, -1, None, {})
    runs: list[dict] = []
    for run in range(cfg.n_runs):
        seed = cfg.seed + run
        label = f"run {run + 1}/{cfg.n_runs}"
        res = _one_run(build, data, cfg, seed, device, world, rank, label, augment)
        runs.append(
            {
                "run": run,
                "seed": seed,
                "best_epoch": res.best_epoch,
                "best_val_loss": res.best_val_loss,
                "epochs": len(res.history["val_loss"]),
                "history": res.history,
            }
        )
        if res.state is not None and res.best_val_loss < best[0]:
            best = (res.best_val_loss, run, res.state, res.history)
    if best[2] is None:
        raise ConfigError("training diverged in every run (non-finite loss); lower lr")
    # A fresh build sheds the DDP / SyncBatchNorm wrapping: the result is a plain module.
    net = build().to(device)
    net.load_state_dict(best[2])
    net.eval()
    return TrainResult(net=net, best_run=best[1], best_val_loss=best[0], history=best[3], runs=runs)


def _wrap(net: nn.Module, n: int, seed: int, device: torch.device, world: int):
    """(module to train, sampler): ``net`` itself, or DDP around it with a DistributedSampler."""
    if world <= 1:
        return net, None
    from torch.nn.parallel import DistributedDataParallel
    from torch.utils.data.distributed import DistributedSampler

    if device.type == "cuda":
        net = nn.SyncBatchNorm.convert_sync_batchnorm(net)
    model = DistributedDataParallel(
        net, device_ids=[device.index] if device.type == "cuda" else None
    )
    return model, DistributedSampler(range(n), shuffle=True, seed=seed, drop_last=False)


def _plateau(cfg: TrainConfig, opt: torch.optim.Optimizer):
    """The per-epoch halving scheduler of ``lr_schedule="plateau"``, else None."""
    if cfg.lr_schedule != "plateau":
        return None
    return torch.optim.lr_scheduler.ReduceLROnPlateau(
        opt, factor=0.5, patience=cfg.plateau_patience - 1, threshold=0.0
    )


def _one_run(
    build: Callable[[], nn.Module],
    data: _Data,
    cfg: TrainConfig,
    seed: int,
    device: torch.device,
    world: int,
    rank: int,
    label: str,
    augment: Augment | None = None,
) -> _RunResult:
    """One seeded run: epochs until ``max_epochs``, divergence or ``patience`` stale epochs."""
    torch.manual_seed(seed)
    # Its own stream, so that a run without augmentation draws the same batches as before.
    aug = None if augment is None else (augment, torch.Generator().manual_seed(seed + AUG_SEED))
    net = build().to(device)
    n = data.X.shape[0]
    model, sampler = _wrap(net, n, seed, device, world)
    opt = _make_optimizer(cfg, model.parameters())
    n_local = len(sampler) if sampler is not None else n
    total_steps = max(1, math.ceil(n_local / cfg.batch_size)) * cfg.max_epochs
    plateau = _plateau(cfg, opt)
    gen = torch.Generator().manual_seed(seed)
    hist: dict[str, list[float]] = {"train_loss": [], "val_loss": [], "lr": []}
    out = _RunResult(math.inf, -1, None, hist)
    step, stale = 0, 0
    bar = tqdm(
        range(cfg.max_epochs),
        desc=f"{type(net).__name__} {label}",
        disable=not cfg.progress or rank != 0,
        leave=False,
    )
    for epoch in bar:
        model.train()
        if sampler is not None:
            sampler.set_epoch(epoch)
            order = torch.as_tensor(list(sampler), device=device)
        else:
            order = torch.randperm(n, generator=gen).to(device)
        per_step = plateau is None  # plateau sets the rate per epoch, below
        total, count, step = _epoch(model, opt, data, order, cfg, per_step, step, total_steps, aug)
        train_loss = _mean_across_ranks(total, count, world, device)
        val_loss = evaluate_loss(net, data.X_val, data.y_val, cfg.k)
        hist["train_loss"].append(train_loss)
        hist["val_loss"].append(val_loss)
        bar.set_postfix(train=f"{train_loss:.4g}", val=f"{val_loss:.4g}")
        hist["lr"].append(float(opt.param_groups[0]["lr"]))
        if not (math.isfinite(train_loss) and math.isfinite(val_loss)):
            break  # diverged: keep what was best before
        if plateau is not None:
            plateau.step(val_loss)
        if val_loss < out.best_val_loss - cfg.min_delta:
            out.best_val_loss, out.best_epoch, stale = val_loss, epoch, 0
            out.state = copy.deepcopy(net.state_dict())
        else:
            stale += 1
            if stale >= cfg.patience:
                break
    bar.close()
    return out


def _epoch(
    model: nn.Module,
    opt: torch.optim.Optimizer,
    data: _Data,
    order: torch.Tensor,
    cfg: TrainConfig,
    per_step_lr: bool,
    step: int,
    total_steps: int,
    aug: tuple[Augment, torch.Generator] | None = None,
) -> tuple[float, int, int]:
    """One pass over ``order`` in mini-batches: (summed loss, samples, optimizer steps so far)."""
    total, count = 0.0, 0
    for i in range(0, order.numel(), cfg.batch_size):
        idx = order[i : i + cfg.batch_size]
        if idx.numel() < 2:
            continue  # batch norm cannot train on a single sample
        if per_step_lr:
            for group in opt.param_groups:
                group["lr"] = cfg.lr * lr_factor(cfg, step, total_steps)
        step += 1
        opt.zero_grad(set_to_none=True)
        w = None if data.w is None else data.w[idx]
        xb, yb = data.X[idx], data.y[idx]
        if aug is not None:
            xb, yb = aug[0](xb, yb, aug[1])
        loss = wrench_loss(model(xb), yb, cfg.k, w)
        loss.backward()
        opt.step()
        total += float(loss.detach()) * idx.numel()
        count += idx.numel()
    return total, count, step


def _mean_across_ranks(total: float, count: int, world: int, device: torch.device) -> float:
    if world > 1:
        import torch.distributed as dist

        t = torch.tensor([total, float(count)], dtype=torch.float64, device=device)
        dist.all_reduce(t)
        total, count = float(t[0]), int(t[1])
    return total / max(count, 1)
