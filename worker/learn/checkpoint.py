"""Resumable checkpoints as safetensors + JSON (never pickle), written atomically (temp dir + rename).

A nested state (dicts, lists, tensors, JSON scalars) is split into a flat tensor dict for safetensors
and a JSON skeleton in which every tensor is replaced by its key; dict keys keep their type (optimiser
states use int keys).
"""

import json
import os
import pathlib
import shutil

import torch
from safetensors.torch import load_file, save_file

PREFIX = "ckpt_"


def flatten(state, tensors: dict[str, torch.Tensor], path: str = "s"):
    """Return the JSON skeleton of ``state``; tensors are moved into ``tensors`` under their path."""
    if isinstance(state, torch.Tensor):
        tensors[path] = state.detach().cpu().contiguous()
        return {"__tensor__": path}
    if isinstance(state, dict):
        return {"__dict__": [[k, flatten(v, tensors, f"{path}.{k}")] for k, v in state.items()]}
    if isinstance(state, list | tuple):
        return [flatten(v, tensors, f"{path}.{i}") for i, v in enumerate(state)]
    if state is None or isinstance(state, bool | int | float | str):
        return state
    raise TypeError(f"Cannot checkpoint a value of type {type(state).__name__} at {path}")


def unflatten(skeleton, tensors: dict[str, torch.Tensor]):
    if isinstance(skeleton, dict) and "__tensor__" in skeleton:
        return tensors[skeleton["__tensor__"]]
    if isinstance(skeleton, dict):
        return {k: unflatten(v, tensors) for k, v in skeleton["__dict__"]}
    if isinstance(skeleton, list):
        return [unflatten(v, tensors) for v in skeleton]
    return skeleton


def save(directory: pathlib.Path, step: int, state: dict, keep: int = 2) -> pathlib.Path:
    """Write ``state`` as checkpoint ``step`` under ``directory``; keeps the newest ``keep``."""
    directory.mkdir(parents=True, exist_ok=True)
    final = directory / f"{PREFIX}{step:012d}"
    tmp = directory / f".tmp_{PREFIX}{step:012d}_{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    tensors: dict[str, torch.Tensor] = {}
    skeleton = flatten(state, tensors)
    save_file(tensors, str(tmp / "state.safetensors"))
    (tmp / "state.json").write_text(json.dumps({"step": step, "state": skeleton}))
    shutil.rmtree(final, ignore_errors=True)
    os.replace(tmp, final)
    for old in list_checkpoints(directory)[: -max(keep, 1)]:
        shutil.rmtree(old, ignore_errors=True)
    return final


def list_checkpoints(directory: pathlib.Path) -> list[pathlib.Path]:
    """Complete checkpoints, oldest first (temp dirs of interrupted writes are ignored)."""
    if not directory.is_dir():
        return []
    found = [
        p
        for p in directory.iterdir()
        if p.is_dir()
        and p.name.startswith(PREFIX)
        and (p / "state.json").is_file()
        and (p / "state.safetensors").is_file()
    ]
    return sorted(found, key=lambda p: p.name)


def load_latest(directory: pathlib.Path) -> tuple[int, dict] | None:
    """(step, state) of the newest complete checkpoint, or None."""
    found = list_checkpoints(directory)
    if not found:
        return None
    meta = json.loads((found[-1] / "state.json").read_text())
    return int(meta["step"]), unflatten(meta["state"], load_file(str(found[-1] / "state.safetensors")))
