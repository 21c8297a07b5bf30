import numpy as np
import pytest
import torch

from primer_il.loss import hungarian_loss, match


def _expert(batch=4, k=6, seed=0):
    gen = torch.Generator().manual_seed(seed)
    return torch.rand(batch, k, 22, generator=gen) * 2 - 1


def test_zero_for_a_permuted_perfect_prediction():
    expert = _expert()
    perm = torch.tensor([3, 0, 5, 1, 4, 2])
    pred = expert[:, perm].clone().requires_grad_(True)
    terms = hungarian_loss(pred, expert, torch.ones(4, 6))
    assert terms.total.item() == pytest.approx(0.0, abs=1e-12)
    assert terms.matched == 24


def test_matching_recovers_the_permutation():
    expert = _expert(batch=1)
    perm = np.array([2, 4, 0, 5, 1, 3])
    rows, cols = match(expert[:, perm], expert, torch.ones(1, 6))
    assert np.array_equal(cols[np.argsort(rows[:, 1])], perm)


def test_positive_for_an_imperfect_prediction_and_gradients_flow():
    expert = _expert()
    pred = (expert + 0.05 * torch.randn_like(expert)).clamp(-1, 1).requires_grad_(True)
    terms = hungarian_loss(pred, expert, torch.ones(4, 6))
    assert terms.total.item() > 0 and terms.pos.item() > 0 and terms.yaw.item() > 0
    terms.total.backward()
    assert pred.grad is not None and pred.grad.abs().sum() > 0


def test_alpha_scales_the_yaw_term_only():
    expert = _expert()
    pred = expert.clone()
    pred[..., 15:21] += 0.1  # yaw error only
    pred[..., 0] += 0.2  # and a position error
    mask = torch.ones(4, 6)
    base = hungarian_loss(pred, expert, mask, alpha=0.0)
    scaled = hungarian_loss(pred, expert, mask, alpha=70.0)
    assert base.yaw.item() == pytest.approx(0.01, rel=1e-4)
    assert scaled.total.item() - base.total.item() == pytest.approx(70.0 * base.yaw.item(), rel=1e-5)
    assert scaled.pos.item() == pytest.approx(base.pos.item())


def test_pos_weight_scales_the_position_term_only():
    expert = _expert()
    pred = expert.clone()
    pred[..., 15:21] += 0.1
    pred[..., 0] += 0.2
    mask = torch.ones(4, 6)
    base = hungarian_loss(pred, expert, mask)
    heavy = hungarian_loss(pred, expert, mask, pos_weight=70.0)
    assert base.pos.item() > 0
    assert heavy.total.item() - base.total.item() == pytest.approx(69.0 * base.pos.item(), rel=1e-5)
    assert heavy.yaw.item() == pytest.approx(base.yaw.item())
    assert heavy.time.item() == pytest.approx(base.time.item())


def test_masked_labels_do_not_count():
    expert = _expert(batch=3)
    pred = expert + 0.1
    mask = torch.tensor([[1.0] * 6, [0.0] * 6, [1, 1, 0, 0, 0, 0]])
    wrong = expert.clone()
    wrong[1] = 5.0  # a failed label: garbage rows must be ignored
    wrong[2, 2:] = -5.0
    masked = hungarian_loss(pred, wrong, mask)
    assert masked.matched == 8
    assert masked.total.item() == pytest.approx(hungarian_loss(pred, expert, mask).total.item())
    none = hungarian_loss(pred.requires_grad_(True), expert, torch.zeros(3, 6))
    assert none.total.item() == 0.0 and none.matched == 0
    none.total.backward()  # still differentiable (a batch of failed labels must not crash training)


def test_fewer_expert_solutions_than_candidates():
    expert = _expert(batch=2, k=1)
    pred = _expert(batch=2, k=6, seed=1)
    pred[:, 4] = expert[:, 0]
    assert hungarian_loss(pred, expert, torch.ones(2, 1)).total.item() == pytest.approx(0.0, abs=1e-12)


def test_bad_arguments():
    with pytest.raises(ValueError, match="alpha"):
        hungarian_loss(_expert(), _expert(), torch.ones(4, 6), alpha=-1.0)
    with pytest.raises(ValueError, match="pos_weight"):
        hungarian_loss(_expert(), _expert(), torch.ones(4, 6), pos_weight=-1.0)
    with pytest.raises(ValueError, match="more expert solutions"):
        hungarian_loss(_expert(k=2), _expert(k=3), torch.ones(4, 3))
