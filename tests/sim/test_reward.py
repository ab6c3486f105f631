import pytest

from worker.sim.events import Contacts, detect_events
from worker.sim.reward import RewardConfig, cos_psi, pose_reward, reward_terms

CFG = RewardConfig()
NONE = Contacts(frozenset(), robot_table=False, arm_object=False, object_table=True)
GRASP = Contacts(frozenset({"thumb", "index"}), robot_table=False, arm_object=False, object_table=False)


def test_table_one_defaults():
    assert (CFG.xi1, CFG.xi2, CFG.xi3, CFG.lambda_th) == (1000, 1, 1, 0.75)
    assert (CFG.z1, CFG.z2, CFG.z3, CFG.z4, CFG.z5) == (1000, 100, 60, 7, 80)


def test_pose_reward_is_piecewise_linear_in_cos_psi():
    assert cos_psi([0, 0, 1], [0, 0, 0], [0, 0, 2]) == pytest.approx(1.0)
    assert pose_reward(1.0, CFG) == pytest.approx(80 * 0.25)
    assert pose_reward(0.0, CFG) == pytest.approx(-7 * 0.75)


def test_eq4_terms_add_up():
    ev = detect_events(NONE, 0.0, 0.06, touched_before=False, last_step=False, collision_ends=True)
    terms = reward_terms(2.0, 2.5, ev, 1.0, CFG)
    assert terms["reward/dist"] == -2.0 and terms["reward/smooth"] == pytest.approx(500.0)
    assert terms["reward/succ"] == 0.0 and terms["reward/total"] == pytest.approx(-2 + 500 + 20)


def test_events_success_collision_and_contact_without_completion():
    lifted = detect_events(GRASP, 0.07, 0.06, touched_before=True, last_step=False, collision_ends=True)
    assert lifted.success and not lifted.contact
    hit = Contacts(frozenset(), robot_table=True, arm_object=False, object_table=True)
    collided = detect_events(hit, 0.0, 0.06, touched_before=True, last_step=False, collision_ends=True)
    assert collided.collision and collided.contact  # collision wins in eq. 5 (priority)
    mid = detect_events(GRASP, 0.0, 0.06, touched_before=True, last_step=False, collision_ends=True)
    assert not mid.contact  # the contact penalty is charged once, when the episode ends unfinished
    end = detect_events(NONE, 0.0, 0.06, touched_before=True, last_step=True, collision_ends=True)
    assert end.contact and reward_terms(0, 0, end, 1.0, CFG)["reward/succ"] == -60
