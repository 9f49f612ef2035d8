"""The offline-RL objective of the paper (IV.C): IQL's value, Q and actor losses plus the MMD term of eq. 20.

Pure functions on tensors, so that each term can be checked by hand. The IQL terms follow
CORL's ``iql.py`` (and the IQL paper): V regresses to the minimum of
the *target* twin Qs at the taken action with the expectile loss, Q1 and Q2 regress to
r + gamma (1 - done) V(s') with V(s') detached, and the actor is advantage weighted with the
weight exp(beta A) clipped and detached. The paper adds a behaviour-cloning term and the MMD
between the node embeddings before and after the BEV cross-attention (its "triple-regularized
actor", eq. 19-20).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import torch
import torch.nn.functional as F

BANDWIDTH_MULTIPLIERS = (0.25, 0.5, 1.0, 2.0, 4.0)  # 2^(-2..2) times the median heuristic
MMD_MAX_NODES = 256  # nodes per side of node_mmd: the kernel matrices stay (512 x 512)
_MIN_BANDWIDTH = 1e-6  # identical samples have median distance 0; the kernel is then 1 for any sigma


class IqlConfig(NamedTuple):
    """IQL's hyper-parameters (CORL's defaults unless said) and the weights of the paper's actor terms.

    The paper gives no values for lambda_BC, lambda_AW and lambda_MMD. lambda_AW = 1 with
    lambda_BC = 0 is CORL's actor exactly; lambda_BC = 0.1 is a light anchor to the behaviour
    policy (a tenth of the AW term at zero advantage, where the weight is 1) that keeps
    low-advantage actions from collapsing to zero probability while the critic is still poor;
    lambda_MMD = 1 puts the MMD (a sum of 5 kernels, so between 0 and 10) on the scale of the
    cross entropy (log K, about 2-4 for our candidate counts). batch is 32 rather than CORL's 256
    (the cost of the BEV U-Net on a CPU; see learned-policy-notes.md).
    """

    tau: float = 0.7  # expectile of the V regression
    beta: float = 3.0  # inverse temperature of the advantage weight (the paper's 1 / tau in eq. 19)
    gamma: float = 0.99
    polyak: float = 0.005  # target critic <- polyak x critic + (1 - polyak) x target critic, every step
    exp_adv_max: float = 100.0
    lr: float = 3e-4  # both optimisers; cosine decay to 0 over the run on the actor
    batch: int = 32
    lambda_aw: float = 1.0
    lambda_bc: float = 0.1
    lambda_mmd: float = 1.0
    reward_scale: float = 100.0  # rewards are divided by R_f = 100, else exp(beta A) sits at the clip


class ActorLoss(NamedTuple):
    """The actor's total loss and its terms (each already a mean over the batch, before its lambda)."""

    total: torch.Tensor
    aw: torch.Tensor
    bc: torch.Tensor
    mmd: torch.Tensor
    weight: torch.Tensor  # mean clipped exp(beta A), for the log


def taken(values: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
    """(B,): ``values`` (B, K) at each row's candidate index ``actions`` (B,)."""
    return values.gather(1, actions.long()[:, None])[:, 0]


def expectile_loss(diff: torch.Tensor, *, tau: float) -> torch.Tensor:
    """mean(|tau - 1(diff < 0)| diff^2): above the expectile weighs tau, below 1 - tau."""
    if not 0.0 < tau < 1.0:
        raise ValueError(f'The expectile tau must lie in (0, 1), not {tau}.')
    weight = torch.abs(tau - (diff < 0).to(diff.dtype))
    return (weight * diff.square()).mean()


def _squared_distances(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """(M, L) squared Euclidean distances between the rows of x (M, d) and y (L, d); no sqrt, so no NaN gradient."""
    cross = x @ y.T
    return (x.square().sum(1)[:, None] + y.square().sum(1)[None, :] - 2.0 * cross).clamp_min(0.0)


def median_bandwidths(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """(5,): the median pairwise distance of the pooled rows (lower median, no gradient) times 2^(-2..2)."""
    with torch.no_grad():
        pooled = torch.cat([x, y]).detach()
        rows, cols = torch.triu_indices(len(pooled), len(pooled), offset=1, device=pooled.device)
        distances = _squared_distances(pooled, pooled)[rows, cols].sqrt()
        median = distances.median() if len(distances) else torch.ones((), device=pooled.device)
        scale = torch.tensor(BANDWIDTH_MULTIPLIERS, dtype=pooled.dtype, device=pooled.device)
        return median.clamp_min(_MIN_BANDWIDTH) * scale


def mmd(x: torch.Tensor, y: torch.Tensor, *, bandwidths: Sequence[float] | torch.Tensor | None = None) -> torch.Tensor:
    """Biased MMD^2 between the rows of x (M, d) and y (L, d) with a sum of Gaussian kernels exp(-d^2 / 2 sigma^2).

    sigma: ``bandwidths`` when given, else the median heuristic times 2^(-2..2) (``median_bandwidths``).
    """
    if x.ndim != 2 or y.ndim != 2 or x.shape[1] != y.shape[1]:
        raise ValueError(f'MMD needs two sample matrices (M, d) and (L, d), not {tuple(x.shape)} and {tuple(y.shape)}.')
    if len(x) == 0 or len(y) == 0:
        raise ValueError('MMD needs at least one sample on each side.')
    sigmas = median_bandwidths(x, y) if bandwidths is None else torch.as_tensor(
        bandwidths, dtype=x.dtype, device=x.device).reshape(-1)
    if len(sigmas) == 0 or bool((sigmas <= 0).any()):
        raise ValueError('MMD bandwidths must be positive and at least one.')
    scale = 1.0 / (2.0 * sigmas.square())

    def kernel_mean(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return torch.exp(-_squared_distances(a, b)[..., None] * scale).sum(-1).mean()

    return kernel_mean(x, x) + kernel_mean(y, y) - 2.0 * kernel_mean(x, y)


def node_mmd(before: torch.Tensor, after: torch.Tensor, node_mask: torch.Tensor, *,
             generator: torch.Generator | None = None, max_nodes: int = MMD_MAX_NODES) -> torch.Tensor:
    """Eq. 20: the MMD between the real nodes' embeddings before (H_t) and after (H_CA) the BEV cross-attention.

    before, after (B, N, d), node_mask (B, N); the real nodes of the whole batch are pooled and,
    beyond ``max_nodes``, the same random subset of them (drawn with ``generator``, a CPU
    generator) is taken on both sides.
    """
    if before.shape != after.shape or before.shape[:2] != node_mask.shape:
        raise ValueError(f'node_mmd needs embeddings (B, N, d) of one shape and a mask (B, N), not '
                         f'{tuple(before.shape)}, {tuple(after.shape)} and {tuple(node_mask.shape)}.')
    x, y = before[node_mask], after[node_mask]
    if len(x) > max_nodes:
        keep = torch.randperm(len(x), generator=generator)[:max_nodes].to(x.device)
        x, y = x[keep], y[keep]
    return mmd(x, y)


def value_loss(v: torch.Tensor, target_q: torch.Tensor, *, tau: float) -> torch.Tensor:
    """L_V (eq. 17): the expectile loss of min(Q1_target, Q2_target)(s, a) - V(s); both (B,), the target detached."""
    return expectile_loss(target_q.detach() - v, tau=tau)


def q_target(rewards: torch.Tensor, next_v: torch.Tensor, dones: torch.Tensor, *, gamma: float) -> torch.Tensor:
    """(B,) r + gamma (1 - done) V(s'), without gradient."""
    return (rewards + gamma * (1.0 - dones) * next_v).detach()


def q_loss(q1: torch.Tensor, q2: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """L_Q (eq. 18) of both twins at the taken action: the mean of their two MSEs to ``target`` (CORL's form)."""
    target = target.detach()
    return 0.5 * (F.mse_loss(q1, target) + F.mse_loss(q2, target))


def actor_loss(logits: torch.Tensor, actions: torch.Tensor, advantage: torch.Tensor, *,
               mmd_term: torch.Tensor | None, config: IqlConfig) -> ActorLoss:
    """Eq. 19 plus eq. 20: lambda_AW mean(w CE) + lambda_BC mean(CE) + lambda_MMD MMD.

    logits (B, K) already masked (-1e8 at infeasible candidates), actions (B,) candidate
    indices, advantage (B,) = Q_target_min(s, a) - V(s); w = min(exp(beta A), exp_adv_max),
    detached; CE the cross entropy of the logits at the taken candidate (-log pi(a|s));
    ``mmd_term`` None counts as 0 (the ablation without MMD, or no BEV injection).
    """
    ce = F.cross_entropy(logits, actions.long(), reduction='none')
    weight = torch.exp(config.beta * advantage.detach()).clamp(max=config.exp_adv_max)
    aw = (weight * ce).mean()
    bc = ce.mean()
    mmd_value = torch.zeros((), device=logits.device) if mmd_term is None else mmd_term
    total = config.lambda_aw * aw + config.lambda_bc * bc + config.lambda_mmd * mmd_value
    return ActorLoss(total, aw, bc, mmd_value, weight.mean())
