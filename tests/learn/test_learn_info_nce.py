import math

import torch

from worker.learn.cl_sac import info_nce


def test_info_nce_matches_hand_computed_value():
    anchors = torch.tensor([[1.0, 0.0], [0.0, 2.0]])
    positives = torch.tensor([[3.0, 0.0], [1.0, 1.0]])
    # cosine similarities: row 0 -> (1, 1/sqrt 2); row 1 -> (0, 1/sqrt 2); temperature 0.1
    s = 1 / math.sqrt(2)
    row0 = -math.log(math.exp(10) / (math.exp(10) + math.exp(10 * s)))
    row1 = -math.log(math.exp(10 * s) / (math.exp(0) + math.exp(10 * s)))
    loss, accuracy = info_nce(anchors, positives, 0.1)
    assert math.isclose(float(loss), (row0 + row1) / 2, rel_tol=1e-5)
    assert float(accuracy) == 1.0  # both rows pick their own positive


def test_info_nce_gradient_pulls_actor_embedding_towards_expert():
    anchors = torch.randn(8, 4)
    positives = torch.randn(8, 4, requires_grad=True)
    loss, _ = info_nce(anchors, positives, 0.1)
    loss.backward()
    stepped = (positives - 0.1 * positives.grad).detach()
    assert float(info_nce(anchors, stepped, 0.1)[0]) < float(loss.detach())


def test_same_state_negatives_enter_the_denominator():
    anchors = torch.tensor([[1.0, 0.0]])
    positives = torch.tensor([[1.0, 1.0]])
    extra = torch.tensor([[[0.0, 1.0]], [[1.0, 0.0]]])  # (M=2, B=1, d)
    s = 1 / math.sqrt(2)
    expected = -math.log(math.exp(10 * s) / (math.exp(10 * s) + math.exp(0) + math.exp(10)))
    loss, accuracy = info_nce(anchors, positives, 0.1, extra)
    assert math.isclose(float(loss), expected, rel_tol=1e-5)
    assert float(accuracy) == 0.0  # the extra negative (1, 0) beats the positive
