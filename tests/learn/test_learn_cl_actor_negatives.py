"""``cl_actor_negatives``: whether InfoNCE pushes the actor's actions away from other states' expert actions."""

import torch
from learn_helpers import random_batch

from worker.learn.cl_sac import CLSAC, info_nce
from worker.learn.config import config_object, resolve_config


def _force_on_matched_positives(detached: bool) -> float:
    """|dL/d positives| when every positive equals its anchor (the actor already at the expert's action)."""
    torch.manual_seed(0)
    anchors = torch.randn(16, 8)
    positives = anchors.clone().requires_grad_(True)
    negatives = positives.detach() if detached else None
    loss, _ = info_nce(anchors, positives, 0.1, batch_negatives=negatives)
    loss.backward()
    return positives.grad.abs().sum().item()


def test_paper_form_pushes_a_matched_action_away_from_other_rows():
    assert _force_on_matched_positives(detached=False) > 1e-3


def test_detached_negatives_leave_a_matched_action_alone():
    assert _force_on_matched_positives(detached=True) < 1e-5


def test_detached_negatives_keep_the_loss_and_the_head_gradient():
    def loss_and_grads(actor_negatives: bool) -> tuple[float, float, float]:
        torch.manual_seed(0)
        cfg = config_object(resolve_config("cl-sac", "fast", {
            "hidden_sizes": [16], "cl_hidden_sizes": [16], "bc_reg_weight": 0.0,
            "cl_actor_negatives": actor_negatives}))
        agent = CLSAC(cfg, 20, 8, torch.device("cpu"))
        batch = random_batch(32)
        torch.manual_seed(1)
        loss, _ = agent.auxiliary_loss(batch)
        loss.backward()
        head = sum(p.grad.abs().sum().item() for p in agent.head.parameters())
        actor = agent.actor.net[-1].bias.grad[:8].abs().sum().item()
        return loss.item(), head, actor

    paper_loss, paper_head, paper_actor = loss_and_grads(True)
    loss, head, actor = loss_and_grads(False)
    assert abs(loss - paper_loss) < 1e-5  # the same value: only where the gradient flows changes
    assert head > 0 and actor > 0
    assert abs(actor - paper_actor) > 1e-6
