"""`dexlab bench reproduce` says whether this machine's demos are the recording the committed files learned from."""

from __future__ import annotations

from tests.bench.factories import make_summary
from worker.bench.plan import ReproduceOptions, plan_jobs
from worker.bench.recordings import recording_notes


def _jobs():  # noqa: ANN202
    return plan_jobs(ReproduceOptions(algorithms=["cl-sac"], seeds=[42, 97], ablation=[]))


def _committed(*digests: str):  # noqa: ANN202
    return [make_summary(seed=s).model_copy(update={"dataset_digest": d}) for s, d in enumerate(digests)]


def test_a_recording_other_than_some_committed_files_is_a_note_naming_both() -> None:
    jobs = _jobs()
    key = (jobs[0].dataset, 15)
    [line] = recording_notes({key: "aaaaaaaa11"}, _committed("aaaaaaaa11", "bbbbbbbb22", "bbbbbbbb22"))
    assert line.startswith(f"note: {jobs[0].dataset} (15 demos) is recording aaaaaaaa here; 1 committed files")
    assert "others from bbbbbbbb (2 files)" in line


def test_the_same_recording_as_every_committed_file_is_said_plainly() -> None:
    jobs = _jobs()
    [line] = recording_notes({(jobs[0].dataset, 15): "cccccccc"}, _committed("cccccccc", "cccccccc"))
    assert not line.startswith("note:") and "as all 2 committed files of it" in line


def test_no_line_without_committed_digests_or_local_demos() -> None:
    jobs = _jobs()
    assert recording_notes({(jobs[0].dataset, 15): "cccccccc"}, [make_summary()]) == []
    assert recording_notes({}, _committed("cccccccc")) == []
