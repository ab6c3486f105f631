"""Exported policies: an MLP's weights as safetensors bytes plus a JSON config; loading never unpickles.

Only the deterministic action path is exported (obs -> normalise -> MLP -> tanh or clip); critics, the
projection head, the log-std head and optimiser state stay behind. ``LoadedPolicy`` computes actions in
numpy (no torch calls, no network classes) and this module imports torch only inside ``export_policy``,
so a robot endpoint loads a policy without importing torch (seconds of CPU on a busy host).
"""

from __future__ import annotations

import hashlib
import json
from typing import TYPE_CHECKING

import numpy as np
from safetensors.numpy import load as load_numpy

if TYPE_CHECKING:
    import torch

FORMAT = "dexlab-policy/1"


def export_policy(
    layers: list[tuple[torch.Tensor, torch.Tensor]],
    *,
    algorithm: str,
    output: str,
    obs_dim: int = 20,
    act_dim: int = 8,
    normalisation: tuple[np.ndarray, np.ndarray] | None = None,
    extra: dict | None = None,
) -> tuple[bytes, dict]:
    """Serialise a ReLU MLP given as (weight (out, in), bias) per layer.

    Args:
        layers: the policy's linear layers in order; ReLU between them.
        algorithm: name recorded in the config.
        output: "tanh" (squashed-Gaussian mean) or "clip" (Gaussian mean clipped to [-1, 1]).
        normalisation: (mean, std) applied to observations first, or None.
        extra: JSON-able fields added under "training" (e.g. the run's config, seed, step).
    """
    import torch
    from safetensors.torch import save as save_torch

    if output not in ("tanh", "clip"):
        raise ValueError(f"Unknown output {output!r}. Available: tanh, clip")
    tensors = {}
    for i, (w, b) in enumerate(layers):
        tensors[f"layers.{i}.weight"] = w.detach().float().cpu().contiguous().clone()
        tensors[f"layers.{i}.bias"] = b.detach().float().cpu().contiguous().clone()
    if normalisation is not None:
        tensors["obs_norm.mean"] = torch.as_tensor(np.asarray(normalisation[0], dtype=np.float32))
        tensors["obs_norm.std"] = torch.as_tensor(np.asarray(normalisation[1], dtype=np.float32))
    config = {
        "format": FORMAT,
        "algorithm": algorithm,
        "observation": {"shape": [obs_dim], "dtype": "float32"},
        "action": {"shape": [act_dim], "dtype": "float32", "low": -1.0, "high": 1.0},
        "normalisation": {"type": "mean_std" if normalisation is not None else "none"},
        "architecture": {
            "type": "mlp",
            "activation": "relu",
            "output": output,
            "layer_sizes": [int(layers[0][0].shape[1])] + [int(w.shape[0]) for w, _ in layers],
        },
        "training": extra or {},
    }
    return save_torch(tensors), config


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


class LoadedPolicy:
    """A deployed policy: deterministic ``act(obs) -> action (8,)`` in numpy."""

    def __init__(
        self,
        layers: list[tuple[np.ndarray, np.ndarray]],
        output: str,
        normalisation: tuple[np.ndarray, np.ndarray] | None,
        config: dict,
    ):
        self.layers, self.output, self.normalisation, self.config = layers, output, normalisation, config

    @classmethod
    def from_bytes(cls, weights: bytes, config: dict) -> LoadedPolicy:
        if config.get("format") != FORMAT:
            raise ValueError(f"Unsupported policy format {config.get('format')!r}; expected {FORMAT!r}")
        arrays = load_numpy(weights)
        n = len(config["architecture"]["layer_sizes"]) - 1
        layers = [
            (arrays[f"layers.{i}.weight"].astype(np.float32), arrays[f"layers.{i}.bias"].astype(np.float32))
            for i in range(n)
        ]
        norm = None
        if config["normalisation"]["type"] == "mean_std":
            norm = (arrays["obs_norm.mean"], arrays["obs_norm.std"])
        output = config["architecture"]["output"]
        if output not in ("tanh", "clip"):
            raise ValueError(f"Unknown policy output {output!r}")
        return cls(layers, output, norm, json.loads(json.dumps(config)))

    def act(self, obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32).reshape(-1)
        if self.normalisation is not None:
            x = (x - self.normalisation[0]) / self.normalisation[1]
        for i, (w, b) in enumerate(self.layers):
            x = w @ x + b
            if i < len(self.layers) - 1:
                x = np.maximum(x, 0.0)
        out = np.tanh(x) if self.output == "tanh" else np.clip(x, -1.0, 1.0)
        return out.astype(np.float32)
