"""The README stays true: its two set-up commands exist, and every setting is documented."""

from __future__ import annotations

from backend.config import Settings
from tests.utils.processes import REPO_ROOT


def test_readme_documents_every_setting() -> None:
    readme = (REPO_ROOT / "README.md").read_text()
    missing = [name for name in Settings.model_fields if f"`DEXLAB_{name.upper()}`" not in readme]
    assert missing == []


def test_readme_commands_are_make_targets() -> None:
    readme = (REPO_ROOT / "README.md").read_text()
    makefile = (REPO_ROOT / "Makefile").read_text()
    for target in ("run", "test"):
        assert f"make {target}" in readme and f"\n{target}:" in makefile
