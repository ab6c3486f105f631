import pathlib
import subprocess
import sys

import pytest

from worker.learn.config import ALGORITHMS, PRESETS, resolve_config


def test_config_imports_without_torch():
    code = "import sys, worker.learn.config; assert 'torch' not in sys.modules, 'torch imported'"
    subprocess.run([sys.executable, "-c", code], check=True, cwd=pathlib.Path(__file__).resolve().parents[2])


@pytest.mark.parametrize("algo", ALGORITHMS)
@pytest.mark.parametrize("preset", PRESETS)
def test_every_algorithm_resolves_with_budget_and_schedule_fields(algo, preset):
    cfg = resolve_config(algo, preset)
    assert cfg["algorithm"] == algo and cfg["preset"] == preset
    for name in ("total_env_steps", "eval_every", "eval_episodes", "checkpoint_every"):
        assert name in cfg


def test_paper_preset_follows_table_two():
    cfg = resolve_config("cl-sac", "paper")
    assert (cfg["gamma"], cfg["lr"], cfg["batch_size"], cfg["hidden_sizes"]) == (
        0.98,
        7.3e-4,
        512,
        [256, 256],
    )
    assert (cfg["buffer_size"], cfg["tau"], cfg["alpha"], cfg["autotune"]) == (300_000, 0.005, 1.0, True)
    assert (cfg["cl_weight"], cfg["cl_temperature"], cfg["cl_dim"]) == (0.5, 0.1, 128)


def test_unknown_algorithm_lists_valid_names():
    with pytest.raises(
        ValueError, match="Unknown algorithm 'x'. Available: bc, sac, bc-sac, cl-sac, awac, ppo"
    ):
        resolve_config("x")


def test_unknown_preset_lists_valid_names():
    with pytest.raises(ValueError, match="Available: paper, fast"):
        resolve_config("sac", "slow")


def test_unknown_field_lists_valid_fields():
    with pytest.raises(ValueError, match="Unknown config field.*'bogus'.*Valid fields:.*batch_size"):
        resolve_config("sac", "fast", {"bogus": 1})


@pytest.mark.parametrize(
    "field,value",
    [
        ("batch_size", "256"),
        ("batch_size", 2.5),
        ("autotune", 1),
        ("obs_norm", "zscore"),
        ("hidden_sizes", [64, "a"]),
        ("gamma", 1.5),
        ("batch_size", 0),
    ],
)
def test_override_values_are_type_and_range_checked(field, value):
    with pytest.raises(ValueError, match=field):
        resolve_config("sac", "fast", {field: value})


def test_overrides_apply_and_ints_become_floats():
    cfg = resolve_config("sac", "fast", {"lr": 1, "hidden_sizes": [64, 64], "target_entropy": -4})
    assert cfg["lr"] == 1.0 and isinstance(cfg["lr"], float)
    assert cfg["hidden_sizes"] == [64, 64] and cfg["target_entropy"] == -4
