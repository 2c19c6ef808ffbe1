"""Crash-safe checkpoints: one .npz of arrays with a JSON metadata entry, never pickle.

Writing goes to a temporary file in the same directory, is flushed and fsync'ed, then
`os.replace`d over the checkpoint (atomic on POSIX) and the directory is fsync'ed: a
kill at any moment leaves either the old or the new checkpoint, never a torn one.
Reading uses `np.load(allow_pickle=False)`. The metadata JSON (entry `meta_json`, UTF-8
bytes as uint8) holds the config, counters, curriculum state and the numpy
bit-generator state, so a resumed run continues bit-identically.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = "mirosot-trainer-checkpoint"
VERSION = 1
META_KEY = "meta_json"


def save_checkpoint(path: str | Path, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    """Atomically write `arrays` and `meta` (JSON-able) to `path`."""
    p = Path(path)
    if META_KEY in arrays:
        raise ValueError(f"array name {META_KEY!r} is reserved")
    body = dict(meta, format=FORMAT, version=VERSION)
    blob = np.frombuffer(json.dumps(body, sort_keys=True).encode("utf-8"), dtype=np.uint8)
    tmp = p.with_name(f".{p.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as fh:
            np.savez(fh, **{k: np.asarray(v) for k, v in arrays.items()}, **{META_KEY: blob})
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    finally:
        if tmp.exists():
            tmp.unlink()
    dir_fd = os.open(p.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


def load_checkpoint(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """(arrays, meta) of a checkpoint; ValueError with the reason if it is not one."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"no checkpoint at {p}")
    try:
        with np.load(p, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError) as err:
        raise ValueError(f"{p} is not a readable checkpoint: {err}") from None
    blob = arrays.pop(META_KEY, None)
    if blob is None:
        raise ValueError(f"{p} has no {META_KEY} entry: not a trainer checkpoint")
    meta = json.loads(blob.tobytes().decode("utf-8"))
    if meta.get("format") != FORMAT or meta.get("version") != VERSION:
        raise ValueError(f"{p}: unsupported checkpoint format {meta.get('format')!r} "
                         f"version {meta.get('version')!r} (expected {FORMAT} {VERSION})")
    return arrays, meta


def rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """The generator's bit-generator state as JSON-able data (PCG64: plain ints)."""
    return json.loads(json.dumps(rng.bit_generator.state))


def rng_from_state(state: dict[str, Any]) -> np.random.Generator:
    name = state.get("bit_generator")
    if name != "PCG64":
        raise ValueError(f"checkpoint RNG is {name!r}; this trainer uses PCG64")
    bg = np.random.PCG64()
    bg.state = state
    return np.random.Generator(bg)
