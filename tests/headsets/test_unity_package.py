"""clients/unity as a Unity package: manifest, assembly definitions, .meta files (a git package is immutable),
and the MonoBehaviour type-checked by mcs against stand-ins of the Unity APIs it uses (not the real assemblies)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

from tests.utils.processes import REPO_ROOT

PACKAGE = REPO_ROOT / "clients" / "unity"


def test_manifest_names_the_xr_hands_dependency_and_an_existing_sample() -> None:
    manifest = json.loads((PACKAGE / "package.json").read_text())
    assert re.fullmatch(r"com(\.[a-z0-9-]+)+", manifest["name"]) and re.fullmatch(r"\d+\.\d+\.\d+", manifest["version"])
    assert "com.unity.xr.hands" in manifest["dependencies"]
    for sample in manifest["samples"]:
        assert (PACKAGE / sample["path"] / "README.md").is_file()


def test_core_assembly_has_no_engine_references_and_the_component_uses_it() -> None:
    core = json.loads((PACKAGE / "Runtime" / "Core" / "Dexlab.Teleop.Core.asmdef").read_text())
    runtime = json.loads((PACKAGE / "Runtime" / "Dexlab.Teleop.asmdef").read_text())
    assert core["noEngineReferences"] is True and core["references"] == []
    assert set(runtime["references"]) == {"Dexlab.Teleop.Core", "Unity.XR.Hands"}


def test_every_imported_asset_has_a_meta_file_with_a_unique_guid() -> None:
    guids = []
    for path in PACKAGE.rglob("*"):
        rel = path.relative_to(PACKAGE)
        if path.suffix == ".meta" or any(part.endswith("~") for part in rel.parts):
            continue  # folders ending in ~ (Samples~) are not imported
        meta = path.with_name(path.name + ".meta")
        assert meta.is_file(), f"{rel} has no .meta file"
        guids.append(re.search(r"^guid: ([0-9a-f]{32})$", meta.read_text(), re.M).group(1))
    for meta in PACKAGE.rglob("*.meta"):
        assert meta.with_suffix("").exists(), f"{meta.relative_to(PACKAGE)} belongs to nothing"
    assert len(guids) == len(set(guids)) > 10


def test_component_type_checks_against_stand_ins_of_the_unity_apis(tmp_path: Path) -> None:
    assert shutil.which("mcs"), "Mono is missing: run scripts/ensure-test-tools.sh"
    sources = [*sorted(str(p) for p in (PACKAGE / "Runtime").rglob("*.cs")),
               str(Path(__file__).parent / "csharp" / "UnityStubs.cs")]
    build = subprocess.run(["mcs", "-langversion:7.2", "-warnaserror+", "-target:library",
                            f"-out:{tmp_path / 'Dexlab.Teleop.dll'}", "-r:System.dll", *sources],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stdout + build.stderr
