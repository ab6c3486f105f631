"""Reading policy artifacts (safetensors weights) from the artifact store."""

from __future__ import annotations

from pathlib import Path
from urllib.parse import urlparse
from urllib.request import url2pathname

from backend.config import get_settings
from backend.db.models import Policy

WEIGHTS_NAME = "policy.safetensors"


def weights_path(policy: Policy) -> Path:
    """Local file of a policy's weights: `artifact_uri` is a path (or file:// URI), relative to the data
    dir unless absolute; a directory means its `policy.safetensors`."""
    uri = policy.artifact_uri
    path = Path(url2pathname(urlparse(uri).path)) if uri.startswith("file://") else Path(uri)
    if not path.is_absolute():
        path = get_settings().data_dir / path
    return path / WEIGHTS_NAME if path.is_dir() else path


def read_weights(policy: Policy) -> bytes:
    """The weights bytes; raises FileNotFoundError when the artifact is gone."""
    return weights_path(policy).read_bytes()
