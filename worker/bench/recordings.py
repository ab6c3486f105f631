"""Which recording this machine's demonstrations are, against the recordings the committed files learned from.

The gateway records the same placements anew on every machine, and two machines have given two recordings
(docs/results.md D22, D26, D27). A run on another recording than a committed file of the same seed is not paired
with it, so `dexlab bench reproduce` says so before it trains.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable

from worker.bench.plan import Job
from worker.bench.results import RunSummary


def recording_digest(dataset: str, n_demos: int) -> str | None:
    """The digest of the first `n_demos` usable demos of `dataset` in this machine's database (None: none)."""
    from backend.db.engine import get_sessionmaker
    from backend.store.episodes import load_training_arrays
    from worker.learn.demos import Demonstrations

    with get_sessionmaker()() as session:
        episodes = load_training_arrays(session, dataset, limit=n_demos)
    return Demonstrations.from_episode_arrays(episodes).digest() if episodes else None


def local_digests(jobs: Iterable[Job]) -> dict[tuple[str, int], str | None]:
    """This machine's `recording_digest` of every dataset and demo count the jobs learn from."""
    wanted = {(j.dataset, j.key.n_demos) for j in jobs if j.dataset and j.key.n_demos}
    return {(dataset, n): recording_digest(dataset, n) for dataset, n in wanted}


def recording_notes(local: dict[tuple[str, int], str | None], committed: Iterable[RunSummary]) -> list[str]:
    """One line per dataset and demo count of `local` (this machine's digests): its digest against the
    digests of the committed files that learned from the same dataset and count."""
    theirs: dict[tuple[str, int], Counter[str]] = {}
    for r in committed:
        if r.dataset and r.n_demos and r.dataset_digest:
            theirs.setdefault((r.dataset, r.n_demos), Counter())[r.dataset_digest] += 1
    lines = []
    for (dataset, n), mine in sorted(local.items()):
        counts = theirs.get((dataset, n), Counter())
        if mine is None or not counts:
            continue
        others = ", ".join(f"{d[:8]} ({k} files)" for d, k in sorted(counts.items()) if d != mine)
        same = counts.get(mine, 0)
        if others:
            lines.append(f"note: {dataset} ({n} demos) is recording {mine[:8]} here; {same} committed files learned "
                         f"from it, others from {others}: new runs pair seed by seed only with the {same}")
        else:
            lines.append(f"{dataset} ({n} demos) is recording {mine[:8]} here, as all {same} committed files of it")
    return lines
