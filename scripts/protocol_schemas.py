"""Print the protocol's JSON Schemas into docs/protocol.md §3 (tests/gateway/test_protocol_doc.py checks it).

    .venv/bin/python scripts/protocol_schemas.py

The models (gateway/protocol.py, worker/robot/protocol.py) are the source of truth; the doc's
three ```json blocks under "## 3. JSON Schemas" are rewritten from them, in order.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DOC = REPO / "docs" / "protocol.md"
SECTION = "## 3. JSON Schemas"
_BLOCK = re.compile(r"```json\n.*?\n```", re.S)


def schema_blocks() -> list[str]:
    """The three schemas (teleop client, teleop server, robot client) as the doc prints them."""
    sys.path.insert(0, str(REPO))
    from gateway.protocol import json_schemas
    from worker.robot.protocol import ROBOT_ADAPTER

    teleop = json_schemas()
    schemas = [teleop["client"], teleop["server"], ROBOT_ADAPTER.json_schema()]
    return ["```json\n" + json.dumps(s, indent=1, ensure_ascii=False) + "\n```" for s in schemas]


def rendered(doc: str) -> str:
    """`doc` with its §3 blocks replaced by the current schemas."""
    head, sep, tail = doc.partition(SECTION)
    if not sep or len(_BLOCK.findall(tail)) != 3:
        raise SystemExit(f"{DOC}: expected three ```json blocks after {SECTION!r}")
    blocks = iter(schema_blocks())
    return head + sep + _BLOCK.sub(lambda _m: next(blocks), tail)


def main() -> None:
    DOC.write_text(rendered(DOC.read_text()))


if __name__ == "__main__":
    main()
