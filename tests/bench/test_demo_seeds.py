"""Reproduction demos are recorded on reset seeds that no run's evaluation uses."""

import pytest

from worker.bench.reproduce import demo_seed
from worker.learn.evaluation import EVAL_SEED_OFFSET


def test_demo_reset_seeds_never_meet_the_evaluation_seeds_of_small_run_seeds():
    recorded, demo_resets = 0, set()
    for batch in (17, 35, 50):  # the batches a 15-demo run, then the Table III ablation record
        base = demo_seed(recorded) * 1000
        new = set(range(base, base + batch))
        assert demo_resets.isdisjoint(new)  # a later batch never repeats an earlier placement
        demo_resets |= new
        recorded += batch
    eval_resets = {EVAL_SEED_OFFSET + seed + i for seed in range(0, 300) for i in range(50)}
    assert demo_resets.isdisjoint(eval_resets)


def test_recording_refuses_to_reach_the_evaluation_seeds():
    with pytest.raises(ValueError, match="evaluation seeds"):
        demo_seed(EVAL_SEED_OFFSET // 1000)
