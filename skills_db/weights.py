"""Weights as safetensors bytes with their sha256: nothing is ever unpickled from the database."""

from __future__ import annotations

import hashlib
from typing import TYPE_CHECKING

from lifelong.skills_db.errors import CorruptWeights

if TYPE_CHECKING:
    import torch


def sha256_of(blob: bytes) -> str:
    return hashlib.sha256(blob).hexdigest()


def to_blob(state: dict[str, torch.Tensor]) -> tuple[bytes, str]:
    """Serialise a state dict; returns (bytes, sha256 hex)."""
    from safetensors.torch import save  # torch loads when weights are read or written, never for a listing

    blob = save({k: v.detach().contiguous().cpu() for k, v in state.items()})
    return blob, sha256_of(blob)


def from_blob(blob: bytes, sha256: str, what: str) -> dict[str, torch.Tensor]:
    """Verify and deserialise; ``what`` names the skill in the error. An empty blob is an empty state dict (a
    network that was not stored, e.g. a skill kept without its critic)."""
    if sha256_of(blob) != sha256:
        raise CorruptWeights(f"{what}: stored weights do not match their sha256 (the database was altered or "
                             "damaged); retrain or restore this skill")
    if not blob:
        return {}
    from safetensors.torch import load

    try:
        return load(blob)
    except Exception as exc:  # safetensors raises its own error types for malformed headers
        raise CorruptWeights(f"{what}: stored weights are not valid safetensors ({exc}); retrain or restore this "
                             "skill") from None
