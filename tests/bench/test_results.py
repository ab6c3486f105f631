"""Result files: names, atomic versioned writes, validation on read, and what counts as a match."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.bench.factories import make_summary
from worker.bench.results import is_stale, load_results, matches, read_result, task_revision, write_result
from worker.bench.summary import describe_cpu, numerics


def test_file_names_separate_comparison_variants_and_the_bc_ablation(tmp_path: Path) -> None:
    assert make_summary("cl-sac", 42).key.path(tmp_path) == tmp_path / "bottle" / "cl-sac-42.json"
    assert (make_summary("cl-sac", 7, variant="nocl").key.path(tmp_path)
            == tmp_path / "bottle" / "cl-sac-nocl-7.json")
    assert (make_summary("bc", 97, n_demos=5, role="ablation", task="drill").key.path(tmp_path)
            == tmp_path / "drill" / "bc-5demos-97.json")


def test_written_file_reads_back_equal_and_leaves_no_temporary(tmp_path: Path) -> None:
    summary = make_summary("sac", 215, 0.4, n_demos=None)
    path = write_result(summary, tmp_path)
    assert read_result(path) == summary
    assert [p.name for p in path.parent.iterdir()] == ["sac-215.json"]
    assert path.stat().st_mode & 0o777 == 0o644
    assert json.loads(path.read_text())["schema_version"] == 1


def test_rewrite_replaces_the_file_whole(tmp_path: Path) -> None:
    write_result(make_summary(success=0.2), tmp_path)
    path = write_result(make_summary(success=0.8), tmp_path)
    assert read_result(path).final.success_rate == 0.8


def test_other_schema_version_is_refused_with_the_file_name(tmp_path: Path) -> None:
    path = write_result(make_summary(), tmp_path)
    path.write_text(path.read_text().replace('"schema_version": 1', '"schema_version": 2'))
    with pytest.raises(ValueError, match=r"cl-sac-42.json: schema_version 2"):
        load_results(tmp_path)


def test_a_file_under_the_wrong_name_is_refused(tmp_path: Path) -> None:
    path = write_result(make_summary(seed=42), tmp_path)
    path.rename(path.with_name("cl-sac-43.json"))
    with pytest.raises(ValueError, match="belongs in"):
        load_results(tmp_path)


def test_unknown_field_is_refused(tmp_path: Path) -> None:
    path = write_result(make_summary(), tmp_path)
    data = json.loads(path.read_text())
    data["surprise"] = 1
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="surprise"):
        read_result(path)


def test_load_results_filters_tasks(tmp_path: Path) -> None:
    write_result(make_summary(task="bottle"), tmp_path)
    write_result(make_summary(task="drill"), tmp_path)
    assert [r.task for r in load_results(tmp_path)] == ["bottle", "drill"]
    assert [r.task for r in load_results(tmp_path, ["drill"])] == ["drill"]


def test_match_needs_the_same_full_config_and_final_evaluation_size() -> None:
    summary = make_summary()
    config = json.loads(json.dumps(summary.config))
    assert matches(summary, {**config, "hidden_sizes": (256, 256)}, 50)  # tuples and lists compare equal
    assert not matches(summary, config, 20)
    assert not matches(summary, {**config, "total_env_steps": 999}, 50)
    assert not matches(summary, {**config, "actor_lr": 1e-4}, 50)  # e.g. a preset default changed in the code


def test_a_config_field_added_since_the_file_was_written_matches_only_at_its_default() -> None:
    summary = make_summary()  # cl-sac
    older = summary.model_copy(update={"config": {k: v for k, v in summary.config.items() if k != "policy_delay"}})
    config = json.loads(json.dumps(summary.config))
    assert matches(older, {**config, "policy_delay": 1}, 50)  # the field's default: the run is as it was
    assert not matches(older, {**config, "policy_delay": 2}, 50)
    assert not matches(older, {**config, "not_a_field": 1}, 50)
    assert not matches(summary, {k: v for k, v in config.items() if k != "policy_delay"}, 50)  # a field removed


def test_a_file_from_an_older_task_revision_is_stale_and_never_matches(tmp_path: Path) -> None:
    summary = make_summary()
    config = json.loads(json.dumps(summary.config))
    assert summary.task_revision == task_revision("bottle") and matches(summary, config, 50)
    path = write_result(summary, tmp_path)
    older = json.loads(path.read_text())
    del older["task_revision"]  # files written before the field existed: revision 1
    path.write_text(json.dumps(older))
    stale = read_result(path)
    assert stale.task_revision == 1 < task_revision("bottle")
    assert is_stale(stale) and not matches(stale, config, 50)


def test_numerics_names_the_code_paths_the_environment_leaves_numpy_and_torch() -> None:
    code = "from worker.bench.summary import numerics; print(numerics())"
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR",
           "ATEN_CPU_CAPABILITY": "default"}
    lowered = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert lowered.stdout.strip() == "numpy baseline, torch DEFAULT"
    assert numerics().startswith("numpy ") and ", torch " in numerics()


def test_cpu_signature_names_vendor_family_model_and_widest_vector_unit() -> None:
    zen3 = {"vendor_id": "AuthenticAMD", "cpu family": "25", "model": "1", "flags": "fpu sse2 avx avx2 fma"}
    assert describe_cpu(zen3) == "AuthenticAMD 25/1 avx2"
    assert describe_cpu({**zen3, "model": "17", "flags": "sse2 avx avx2 avx512f"}) == "AuthenticAMD 25/17 avx512f"
    assert describe_cpu({"model name": "qemu"}) is None


def test_a_file_from_before_the_cpu_field_still_reads(tmp_path: Path) -> None:
    path = write_result(make_summary(), tmp_path)
    data = json.loads(path.read_text())
    del data["machine"]["cpu"]
    path.write_text(json.dumps(data))
    assert read_result(path).machine.cpu is None
