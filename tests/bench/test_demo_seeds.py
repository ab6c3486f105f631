"""Reproduction demos are recorded on reset seeds that no run's evaluation uses."""

from pathlib import Path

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


@pytest.mark.parametrize(("spread", "batch", "dataset"), [(True, "15", "repro-spread-bottle"),
                                                          (False, "17", "repro-bottle")])
def test_reproduce_records_its_demos_stratified_unless_told_otherwise(monkeypatch: pytest.MonkeyPatch,
                                                                      spread: bool, batch: str, dataset: str):
    import contextlib

    import worker.bench.reproduce as rp
    from worker.bench.plan import ReproduceOptions, plan_jobs

    calls: list[list[str]] = []
    counts = iter([0, 15])
    monkeypatch.setattr(rp, "usable_demos", lambda name: next(counts))
    monkeypatch.setattr(rp, "recorded_episodes", lambda name: 0)
    monkeypatch.setattr(rp, "session_scope", contextlib.nullcontext)
    monkeypatch.setattr(rp, "create_token", lambda session, **kw: (None, "tok"))
    monkeypatch.setattr(rp, "start_gateway", lambda log: (object(), "ws://127.0.0.1:1234"))
    monkeypatch.setattr(rp, "stop_process", lambda proc: None)
    monkeypatch.setattr(rp.subprocess, "run", lambda args, check: calls.append(list(args)))
    opts = ReproduceOptions(algorithms=["bc"], seeds=[42], ablation=[], spread=spread)
    rp.record_demos(plan_jobs(opts), opts, Path("logs"), lambda text: None)
    (args,) = calls
    from worker.bench.results import task_revision

    revised = f"{dataset}-r{task_revision('bottle')}"
    assert args[args.index("--dataset") + 1] == revised and args[args.index("--episodes") + 1] == batch
    assert ("--spread" in args) is spread and args[args.index("--seed") + 1] == "1"
    assert args[args.index("--url") + 1] == "ws://127.0.0.1:1234"  # its own gateway, not the configured port


def _recorder(monkeypatch: pytest.MonkeyPatch) -> list[tuple[int, int]]:
    """Fake the gateway and the database: every recorded episode succeeds; returns (episodes, seed) batches."""
    import contextlib

    import worker.bench.reproduce as rp

    batches: list[tuple[int, int]] = []
    total = lambda name: sum(n for n, _ in batches)  # noqa: E731 - one dataset
    monkeypatch.setattr(rp, "usable_demos", total)
    monkeypatch.setattr(rp, "recorded_episodes", total)
    monkeypatch.setattr(rp, "session_scope", contextlib.nullcontext)
    monkeypatch.setattr(rp, "create_token", lambda session, **kw: (None, "tok"))
    monkeypatch.setattr(rp, "start_gateway", lambda log: (object(), "ws://127.0.0.1:1234"))
    monkeypatch.setattr(rp, "stop_process", lambda proc: None)
    monkeypatch.setattr(rp.subprocess, "run", lambda args, check: batches.append(
        (int(args[args.index("--episodes") + 1]), int(args[args.index("--seed") + 1]))))
    return batches


@pytest.mark.parametrize("asks", [[[15], [5, 50]], [[50, 30]], [[5], [30], [50]]])
def test_a_dataset_is_recorded_in_the_same_batches_whichever_run_asks_first(monkeypatch: pytest.MonkeyPatch,
                                                                           asks: list[list[int]]):
    """The main count's grid, then one grid up to Table III's 50, so the first 15 demos are the same grid
    (and the same seeds) whether a 15-demo run or the 50-demo ablation recorded the dataset first."""
    import worker.bench.reproduce as rp
    from worker.bench.plan import ReproduceOptions, plan_jobs

    batches = _recorder(monkeypatch)
    for counts in asks:  # each list: one reproduce invocation's demo counts
        opts = ReproduceOptions(algorithms=["bc"], seeds=[42], ablation=[c for c in counts if c != 15])
        rp.record_demos(plan_jobs(opts), opts, Path("logs"), lambda text: None)
    assert batches == [(15, 1), (35, 16)]


def test_two_reproductions_record_through_gateways_of_their_own(dexlab_env: dict[str, str], tmp_path: Path):
    """Two `bench reproduce` side by side each get a listening gateway on its own port (SO_REUSEPORT would
    otherwise let the second share the first one's port and lose its headset when the first stops)."""
    import worker.bench.reproduce as rp

    first, url_a = rp.start_gateway(tmp_path / "a.log")
    try:
        second, url_b = rp.start_gateway(tmp_path / "b.log")
        try:
            assert url_a != url_b and first.poll() is None and second.poll() is None
        finally:
            rp.stop_process(second)
    finally:
        rp.stop_process(first)
    assert first.returncode is not None and second.returncode is not None


def test_a_gateway_that_dies_at_start_is_a_clear_error(monkeypatch: pytest.MonkeyPatch, tmp_path: Path):
    import subprocess
    import sys

    import worker.bench.reproduce as rp

    monkeypatch.setattr(rp, "_spawn", lambda args, log: subprocess.Popen([sys.executable, "-c", "raise SystemExit(3)"]))
    with pytest.raises(RuntimeError, match="exited with status 3 before it listened"):
        rp.start_gateway(tmp_path / "gw.log")


def test_a_second_recorder_of_the_same_dataset_waits_for_the_first(dexlab_env: dict[str, str]):
    import threading

    from worker.bench.reproduce import recording_lock

    entered = threading.Event()

    def second() -> None:
        with recording_lock("repro-spread-ball-r3"):
            entered.set()

    with recording_lock("repro-spread-ball-r3"):
        thread = threading.Thread(target=second)
        thread.start()
        assert not entered.wait(0.3)  # held: the second recorder cannot check the dataset yet
        with recording_lock("repro-spread-drill-r4"):  # another dataset is not held up
            pass
    thread.join(5)
    assert entered.is_set()
