import pytest

import worker.sim


@pytest.fixture(params=worker.sim.TASKS)
def task(request) -> str:
    return request.param


@pytest.fixture
def make():
    envs = []

    def _make(task: str, **options):
        env = worker.sim.make_env(task, **options)
        envs.append(env)
        return env

    yield _make
    for env in envs:
        env.close()
