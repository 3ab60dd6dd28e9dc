"""Checkpoints as data only: a documented format that carries no code, verified
before anything of it is used (docs/reference/run-file.md, Checkpoints).

A checkpoint (``RUN.h5.ckpt``) is a NumPy ``.npz`` archive, read with
``allow_pickle=False``: one ``skeleton`` (UTF-8 JSON in a uint8 array) and
the arrays it refers to (``a0``, ``a1``, …). The skeleton holds numbers,
strings, booleans and null as themselves, and tags the rest: ``{"$array":
"aK"}`` a NumPy array, ``{"$bytes": "aK"}`` bytes (a uint8 array; the
rigid engine's own state), ``{"$tuple": [...]}``, ``{"$dict": [[key,
value], ...]}`` (keys of any of these kinds). Nothing else can be written,
so nothing else can be read back.

Its top level is the simulation's snapshot (:meth:`cosim.simulation.Simulation.checkpoint`)
with the scene as its resolved TOML, the particle state as its fields, the
rigid engine's state as its backend gives it (plain data), and ``format``,
``engine`` and ``engine_version`` beside the run's identity. The run file
keeps the SHA-256 of every checkpoint it accepts
(:data:`cosim.output.CHECKPOINT_HASHES`); a checkpoint is opened only when its
bytes hash to one of them, so a damaged, truncated or foreign file is refused
before it is parsed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.metadata
import io
import json
import zipfile

import numpy as np

import fluid
import rigid

from .scene import scene_from_dict
from .schema import Scene, to_toml, tomllib

#: what a checkpoint says it is
FORMAT = "cosim-checkpoint/1"


class CheckpointError(ValueError):
    """A checkpoint that cannot be used; the message names the file and why."""


def digest(data: bytes) -> str:
    """SHA-256 (hex) of a checkpoint's bytes."""
    return hashlib.sha256(data).hexdigest()


def engine_version(backend: str) -> str:
    """The installed version of backend ``backend``'s engine ("" for one that
    needs no package)."""
    package = rigid.engine(backend).package
    return "" if package is None else importlib.metadata.version(package)


# ------------------------------------------------------------------- writing
def _encode(value, arrays: list):
    """The skeleton of ``value``, its arrays and bytes appended to ``arrays``."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, float, np.integer, np.floating, np.bool_)):
        return value.item() if isinstance(value, np.generic) else value
    if isinstance(value, (bytes, bytearray)):
        arrays.append(np.frombuffer(bytes(value), dtype=np.uint8))
        return {"$bytes": f"a{len(arrays) - 1}"}
    if isinstance(value, np.ndarray):
        if value.dtype.hasobject:
            raise TypeError("a checkpoint holds no object arrays")
        arrays.append(value)
        return {"$array": f"a{len(arrays) - 1}"}
    if isinstance(value, tuple):
        return {"$tuple": [_encode(v, arrays) for v in value]}
    if isinstance(value, list):
        return [_encode(v, arrays) for v in value]
    if isinstance(value, dict):
        return {"$dict": [[_encode(k, arrays), _encode(v, arrays)] for k, v in value.items()]}
    raise TypeError(f"a checkpoint holds plain data only, not {type(value).__name__}")


def _engine(snapshot: dict) -> tuple[str, str]:
    """(engine, its version) whose state the snapshot holds; ("", "") when it
    holds none (no dynamic block)."""
    if snapshot["rigid"] is None:
        return "", ""
    backend = snapshot["scene"].rigid.backend
    return backend, engine_version(backend)


def _as_data(snapshot: dict) -> dict:
    """The snapshot with its scene as TOML and its particle state as fields."""
    out = dict(snapshot)
    scene: Scene = snapshot["scene"]
    out["scene"] = {"toml": to_toml(scene), "source": scene.source}
    state = snapshot["fluid"]
    if state is not None:
        out["fluid"] = {f.name: getattr(state, f.name) for f in dataclasses.fields(state)
                        if f.name != "neighbors"}
    out["format"] = FORMAT
    out["engine"], out["engine_version"] = _engine(snapshot)
    return out


def dump(snapshot: dict) -> bytes:
    """The bytes of a checkpoint of ``snapshot`` (the simulation's, with the
    run's identity)."""
    arrays: list = []
    skeleton = _encode(_as_data(snapshot), arrays)
    text = np.frombuffer(json.dumps(skeleton).encode(), dtype=np.uint8)
    buffer = io.BytesIO()
    np.savez(buffer, skeleton=text, **{f"a{k}": a for k, a in enumerate(arrays)})
    return buffer.getvalue()


# ------------------------------------------------------------------- reading
def _decode(value, arrays):
    """The value of a skeleton node (:func:`_encode`'s inverse)."""
    if isinstance(value, list):
        return [_decode(v, arrays) for v in value]
    if not isinstance(value, dict):
        return value
    (tag, inner), = value.items()
    if tag == "$array":
        return arrays[inner]
    if tag == "$bytes":
        return arrays[inner].tobytes()
    if tag == "$tuple":
        return tuple(_decode(v, arrays) for v in inner)
    if tag == "$dict":
        return {_decode(k, arrays): _decode(v, arrays) for k, v in inner}
    raise ValueError(f"unknown tag {tag}")


def load(data: bytes, path: str, accepted: list[str]) -> dict:
    """The snapshot in checkpoint bytes ``data`` (read from ``path``).

    Raises CheckpointError, naming ``path``, before anything is parsed when
    the bytes' SHA-256 is not among ``accepted`` (the run file's); then when
    the content is not a checkpoint of this format, or holds the state of a
    rigid engine that is not the one installed here at the same version.
    """
    if not accepted:
        raise CheckpointError(f"{path}: its run file keeps no checksum of it (a run of an "
                              "earlier version): not resumed, nothing changed")
    if digest(data) not in accepted:
        raise CheckpointError(f"{path}: damaged, truncated or not this run's checkpoint (its "
                              "SHA-256 is not the one its run file keeps): not resumed, "
                              "nothing changed")
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as archive:
            arrays = {name: archive[name] for name in archive.files}
        snapshot = _decode(json.loads(arrays.pop("skeleton").tobytes()), arrays)
        if snapshot.get("format") != FORMAT:
            raise ValueError(f"format {snapshot.get('format')!r}")
        scene = snapshot["scene"]
        snapshot["scene"] = scene_from_dict(tomllib.loads(scene["toml"]), source=scene["source"])
        if snapshot["fluid"] is not None:
            snapshot["fluid"] = fluid.ParticleState(**snapshot["fluid"])
        engine, version = snapshot["engine"], snapshot["engine_version"]
        here = _engine(snapshot)
    except (ValueError, KeyError, TypeError, AttributeError, OSError, RecursionError,
            zipfile.BadZipFile) as err:
        raise CheckpointError(f"{path}: not a {FORMAT} checkpoint ({err}): not resumed, "
                              "nothing changed") from None
    if (engine, version) != here:
        raise CheckpointError(f"{path}: holds the state of {engine} {version}, this run "
                              f"would restore it into {here[0]} {here[1]}: not resumed, "
                              "nothing changed")
    return snapshot
