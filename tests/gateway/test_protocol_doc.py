"""docs/protocol.md §3 holds exactly the JSON Schemas of the protocol models."""

from __future__ import annotations

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "protocol_schemas.py"


def _script():  # noqa: ANN202
    spec = importlib.util.spec_from_file_location("protocol_schemas", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_protocol_doc_schemas_match_the_models() -> None:
    script = _script()
    doc = script.DOC.read_text()
    assert script.rendered(doc) == doc, "docs/protocol.md §3 is stale: run .venv/bin/python scripts/protocol_schemas.py"


def test_a_changed_model_shows_as_a_stale_doc() -> None:
    script = _script()
    doc = script.DOC.read_text()
    stale = doc.replace('"title": "HandFrame"', '"title": "HandFrameOld"', 1)
    assert stale != doc and script.rendered(stale) == doc
