"""The IQL and MMD losses against values worked out by hand on tiny tensors."""

from __future__ import annotations

import math

import pytest
import torch

from asr_policy.learned.losses import (
    IqlConfig,
    actor_loss,
    expectile_loss,
    median_bandwidths,
    mmd,
    node_mmd,
    q_loss,
    q_target,
    taken,
    value_loss,
)

MASKED = -1e8


def test_expectile_loss_weighs_positive_errors_by_tau_and_negative_by_one_minus_tau() -> None:
    # diff 2 -> 0.7 x 4 = 2.8; diff -1 -> 0.3 x 1 = 0.3; mean 1.55
    assert expectile_loss(torch.tensor([2.0, -1.0]), tau=0.7).item() == pytest.approx(1.55)
    # tau 0.5 is half the MSE: (4 + 1) / 2 / 2
    assert expectile_loss(torch.tensor([2.0, -1.0]), tau=0.5).item() == pytest.approx(1.25)
    with pytest.raises(ValueError, match='tau'):
        expectile_loss(torch.zeros(2), tau=1.0)


def test_mmd_with_one_bandwidth_matches_the_hand_computed_value() -> None:
    x, y = torch.tensor([[0.0], [1.0]]), torch.tensor([[2.0]])
    # sigma 1: Kxx = [[1, e^-1/2], [e^-1/2, 1]] -> mean (1 + e^-1/2) / 2; Kyy = 1;
    # Kxy = [e^-4/2, e^-1/2] -> mean (e^-2 + e^-1/2) / 2; MMD^2 = 1.5 - e^-1/2 / 2 - e^-2
    one = 1.5 - 0.5 * math.exp(-0.5) - math.exp(-2.0)
    assert mmd(x, y, bandwidths=[1.0]).item() == pytest.approx(one, rel=1e-6)
    # sigma 2 (2 sigma^2 = 8): 1.5 - e^-1/8 / 2 - e^-1/2; the kernels of several bandwidths add up
    two = 1.5 - 0.5 * math.exp(-1 / 8) - math.exp(-0.5)
    assert mmd(x, y, bandwidths=[1.0, 2.0]).item() == pytest.approx(one + two, rel=1e-6)


def test_median_heuristic_scales_the_median_pairwise_distance_by_powers_of_two() -> None:
    x, y = torch.tensor([[0.0], [1.0]]), torch.tensor([[3.0]])
    # pooled {0, 1, 3}: distances 1, 3, 2 -> median 2 -> sigmas 0.5, 1, 2, 4, 8
    assert median_bandwidths(x, y).tolist() == pytest.approx([0.5, 1.0, 2.0, 4.0, 8.0])
    assert mmd(x, y).item() == pytest.approx(mmd(x, y, bandwidths=[0.5, 1.0, 2.0, 4.0, 8.0]).item(), rel=1e-6)


def test_mmd_is_zero_for_identical_samples_and_grows_with_a_shift() -> None:
    generator = torch.Generator().manual_seed(0)
    x = torch.randn(200, 4, generator=generator)
    same_law = torch.randn(200, 4, generator=generator)
    assert mmd(x, x).item() == pytest.approx(0.0, abs=1e-5)
    values = [mmd(x, same_law + shift).item() for shift in (0.0, 0.5, 1.0, 2.0)]
    assert values[0] < 0.05
    assert values == sorted(values) and values[-1] > 20 * values[0]


def test_mmd_refuses_mismatched_samples() -> None:
    with pytest.raises(ValueError, match='sample matrices'):
        mmd(torch.zeros(3, 2), torch.zeros(3, 4))
    with pytest.raises(ValueError, match='positive'):
        mmd(torch.zeros(3, 2), torch.ones(3, 2), bandwidths=[0.0])


def test_node_mmd_pools_only_the_real_nodes_and_has_a_finite_gradient() -> None:
    generator = torch.Generator().manual_seed(1)
    before = torch.randn(2, 5, 3, generator=generator)
    after = (before + 1.0).requires_grad_(True)
    mask = torch.tensor([[True, True, True, False, False], [True, True, False, False, False]])
    garbage = after.detach().clone()
    garbage[~mask] = 1e3  # padded rows must not count
    expected = mmd(before[mask], after[mask])
    assert node_mmd(before, after, mask).item() == pytest.approx(expected.item(), rel=1e-6)
    assert node_mmd(before, garbage, mask).item() == pytest.approx(expected.item(), rel=1e-6)
    node_mmd(before, after, mask).backward()
    assert after.grad is not None and torch.isfinite(after.grad).all() and after.grad[mask].abs().sum() > 0
    assert (after.grad[~mask] == 0).all()


def test_node_mmd_subsamples_the_same_nodes_on_both_sides() -> None:
    generator = torch.Generator().manual_seed(2)
    before = torch.randn(4, 100, 3, generator=generator)
    mask = torch.ones(4, 100, dtype=torch.bool)
    # identical embeddings stay at MMD 0 only if both sides keep the same subset of the 400 nodes
    assert node_mmd(before, before.clone(), mask, generator=generator, max_nodes=50).item() == pytest.approx(
        0.0, abs=1e-5)
    first = node_mmd(before, before + 1, mask, generator=torch.Generator().manual_seed(3), max_nodes=50)
    again = node_mmd(before, before + 1, mask, generator=torch.Generator().manual_seed(3), max_nodes=50)
    assert first.item() == again.item() > 0.1


def test_value_loss_regresses_v_to_the_detached_target_expectile() -> None:
    v = torch.tensor([1.0, 2.0], requires_grad=True)
    target = torch.tensor([2.0, 1.0], requires_grad=True)
    loss = value_loss(v, target, tau=0.7)
    # diff = target - v = [1, -1] -> (0.7 x 1 + 0.3 x 1) / 2 = 0.5
    assert loss.item() == pytest.approx(0.5)
    loss.backward()
    # d/dv of mean(w (t - v)^2) = -2 w (t - v) / B = [-0.7, 0.3]
    assert v.grad.tolist() == pytest.approx([-0.7, 0.3])
    assert target.grad is None


def test_q_loss_is_the_mean_of_both_twins_mse_to_the_bellman_target() -> None:
    next_v = torch.tensor([2.0, 4.0], requires_grad=True)
    target = q_target(torch.tensor([1.0, 0.5]), next_v, torch.tensor([0.0, 1.0]), gamma=0.5)
    # r + gamma (1 - done) V(s') = [1 + 0.5 x 2, 0.5 + 0] = [2, 0.5]
    assert target.tolist() == pytest.approx([2.0, 0.5]) and not target.requires_grad
    q_values = torch.tensor([[2.0, 9.0], [7.0, 1.0]])
    q1 = taken(q_values, torch.tensor([0, 1]))
    assert q1.tolist() == [2.0, 1.0]
    # MSE(q1) = (0 + 0.25) / 2 = 0.125, MSE(q2 = [1, 0.5]) = (1 + 0) / 2 = 0.5 -> mean 0.3125
    assert q_loss(q1, torch.tensor([1.0, 0.5]), target).item() == pytest.approx(0.3125)


def test_actor_loss_combines_the_weighted_and_plain_cross_entropy_and_the_mmd() -> None:
    logits = torch.tensor([[0.0, 0.0, MASKED], [0.0, math.log(3.0), MASKED]], requires_grad=True)
    actions = torch.tensor([0, 1])
    advantage = torch.tensor([0.0, math.log(2.0) / 3.0], requires_grad=True)
    config = IqlConfig(beta=3.0, exp_adv_max=100.0, lambda_aw=1.0, lambda_bc=0.1, lambda_mmd=2.0)
    loss = actor_loss(logits, actions, advantage, mmd_term=torch.tensor(0.5), config=config)
    # the masked third candidate takes no probability: CE row 0 = ln 2, row 1 = -ln(3/4);
    # weights exp(3 A) = [1, 2]
    ce0, ce1 = math.log(2.0), math.log(4.0 / 3.0)
    assert loss.aw.item() == pytest.approx((ce0 + 2.0 * ce1) / 2, rel=1e-6)
    assert loss.bc.item() == pytest.approx((ce0 + ce1) / 2, rel=1e-6)
    assert loss.weight.item() == pytest.approx(1.5, rel=1e-6)
    assert loss.total.item() == pytest.approx(loss.aw.item() + 0.1 * loss.bc.item() + 2.0 * 0.5, rel=1e-6)
    loss.total.backward()
    assert advantage.grad is None and logits.grad is not None and logits.grad[:, 2].abs().max() < 1e-6


def test_actor_weight_is_clipped_at_exp_adv_max_and_no_mmd_counts_as_zero() -> None:
    logits = torch.tensor([[0.0, 0.0]])
    config = IqlConfig(beta=3.0, exp_adv_max=100.0, lambda_bc=0.0)
    loss = actor_loss(logits, torch.tensor([1]), torch.tensor([10.0]), mmd_term=None, config=config)
    # exp(30) is clipped to 100: AW = 100 ln 2
    assert loss.aw.item() == pytest.approx(100 * math.log(2.0), rel=1e-6)
    assert loss.mmd.item() == 0.0 and loss.total.item() == pytest.approx(loss.aw.item(), rel=1e-6)
