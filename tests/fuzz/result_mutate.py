"""Seeded mutators of saved results (the ``.json`` sidecar and the ``.npz`` arrays).

A seed is a real result of :func:`aik_pin.track`, saved with
:meth:`~aik_pin.TrackingResult.save`. Each mutator breaks one thing in it: a field of the
wrong type, a deleted key, JSON nested far too deep, a truncated or garbled file,
non-finite numbers, an array with the wrong rows, type, rank or missing, a corrupted zip,
state names that do not match the arrays. A case's payload is both files packed by
:func:`pack` (:func:`unpack` splits them).
"""

from __future__ import annotations

import functools
import io
import json
import math
import tempfile
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .mutate import Case

Files = tuple[bytes, bytes]  # (json, npz)
ResultMutation = Callable[[dict[str, Any], dict[str, np.ndarray], np.random.Generator], Files]

WRONG_VALUES: tuple[Any, ...] = (
    "false",
    "true",
    "0",
    0,
    1,
    -1,
    1e308,
    [],
    {},
    None,
    [[1.0]],
    {"a": 1},
    "x",
    2.5,
    True,
)
BAD_NUMBERS: tuple[float, ...] = (math.nan, math.inf, -math.inf, 1e308, -1e308, -1.0, 0.0)
HEADER = 8  # bytes of the JSON length in a packed payload


def pack(json_bytes: bytes, npz_bytes: bytes) -> bytes:
    return len(json_bytes).to_bytes(HEADER, "little") + json_bytes + npz_bytes


def unpack(payload: bytes) -> Files:
    n = int.from_bytes(payload[:HEADER], "little")
    return payload[HEADER : HEADER + n], payload[HEADER + n :]


@functools.cache
def seeds() -> tuple[tuple[str, bytes, bytes], ...]:
    """``(name, json, npz)`` of two real results: the three-link arm under TIK (RK4), and
    the UR5 under CLIK with its joint limits enforced (so ``at_bound`` and ``limits`` are
    filled)."""
    import aik_pin

    three = aik_pin.robots.three_link()
    q0 = np.array([math.pi, -math.pi / 2, -math.pi / 2])
    runs = {
        "three_link_tik": aik_pin.track(
            three,
            aik_pin.trajectories.paper_three_link(),
            aik_pin.TIK.matched(20.0),
            q0=q0,
            duration=0.05,
            dt=0.005,
            integrator="rk4",
        ),
    }
    ur5 = aik_pin.robots.example("ur5")
    q_ur5 = np.array([0.0, -1.2, 1.6, -1.9, -1.57, 0.0])
    x0 = ur5.task_pose(q_ur5)
    circle = aik_pin.trajectories.Circle(
        tuple((x0 - [0.05, 0.0, 0.0]).tolist()), 0.05, 2.0, (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
    )
    runs["ur5_clik_limits"] = aik_pin.track(
        ur5, circle, aik_pin.CLIK(10.0), q0=q_ur5, duration=0.05, dt=0.005, joint_limits=True
    )
    out = []
    with tempfile.TemporaryDirectory(prefix="aik_pin_seed_") as folder:
        for name, result in runs.items():
            npz, js = result.save(Path(folder) / name)
            out.append((name, js.read_bytes(), npz.read_bytes()))
    return tuple(out)


def _arrays(npz_bytes: bytes) -> dict[str, np.ndarray]:
    with np.load(io.BytesIO(npz_bytes), allow_pickle=False) as npz:
        return {k: npz[k] for k in npz.files}


def _npz(arrays: dict[str, np.ndarray]) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


def _json(meta: dict[str, Any]) -> bytes:
    return json.dumps(meta).encode()  # NaN and Infinity tokens allowed, as json.loads reads them


def _key(meta: dict[str, Any], rng: np.random.Generator) -> str:
    keys = sorted(meta)
    return keys[int(rng.integers(len(keys)))]


def _array_name(arrays: dict[str, np.ndarray], rng: np.random.Generator) -> str:
    names = sorted(arrays)
    return names[int(rng.integers(len(names)))]


def _choice(rng: np.random.Generator, values: tuple[Any, ...]) -> Any:
    return values[int(rng.integers(len(values)))]


# --------------------------------------------------------------------------- JSON side
def json_wrong_type(meta: dict[str, Any], arrays: dict[str, np.ndarray], rng: Any) -> Files:
    meta[_key(meta, rng)] = _choice(rng, WRONG_VALUES)
    return _json(meta), _npz(arrays)


def json_delete_key(meta: dict[str, Any], arrays: dict[str, np.ndarray], rng: Any) -> Files:
    del meta[_key(meta, rng)]
    return _json(meta), _npz(arrays)


def json_deep_nest(meta: dict[str, Any], arrays: dict[str, np.ndarray], rng: Any) -> Files:
    depth = int(_choice(rng, (200, 5_000, 100_000, 1_000_000)))
    meta[_key(meta, rng)] = "__NEST__"
    opener, closer = _choice(rng, (("[", "]"), ('{"a":', "}")))
    text = _json(meta).decode().replace('"__NEST__"', opener * depth + "1" + closer * depth, 1)
    return text.encode(), _npz(arrays)


def json_truncate(meta: dict[str, Any], arrays: dict[str, np.ndarray], rng: Any) -> Files:
    text = _json(meta)
    return text[: int(rng.integers(len(text)))], _npz(arrays)


def json_garbage(meta: dict[str, Any], arrays: dict[str, np.ndarray], rng: Any) -> Files:
    text = bytearray(_json(meta))
    at = int(rng.integers(len(text)))
    text[at:at] = rng.integers(0, 256, size=int(rng.integers(1, 64)), dtype=np.uint8).tobytes()
    return bytes(text), _npz(arrays)


def json_bad_number(meta: dict[str, Any], arrays: dict[str, np.ndarray], rng: Any) -> Files:
    key = _choice(rng, ("dt", "metrics", "limits", "success", "format"))
    value = _choice(rng, BAD_NUMBERS)
    if key == "metrics" and isinstance(meta.get("metrics"), dict) and meta["metrics"]:
        name = sorted(meta["metrics"])[int(rng.integers(len(meta["metrics"])))]
        meta["metrics"][name] = value
    elif key == "limits" and isinstance(meta.get("limits"), dict) and meta["limits"]:
        meta["limits"][_key(meta["limits"], rng)] = value
    else:
        meta[key] = value
    return _json(meta), _npz(arrays)


def state_names(meta: dict[str, Any], arrays: dict[str, np.ndarray], rng: Any) -> Files:
    names = list(meta.get("state_names", []))
    meta["state_names"] = _choice(
        rng, (names + ["ghost"], names[:-1] or ["ghost"], [1, 2], "s", None, names * 2, [[]])
    )
    return _json(meta), _npz(arrays)


# --------------------------------------------------------------------------- npz side
def npz_rows(meta: dict[str, Any], arrays: dict[str, np.ndarray], rng: Any) -> Files:
    name = _array_name(arrays, rng)
    arr = arrays[name]
    if arr.ndim and arr.shape[0] > 1 and rng.random() < 0.6:
        arrays[name] = arr[: int(rng.integers(arr.shape[0]))]
    else:
        arrays[name] = np.concatenate([arr, arr]) if arr.ndim else np.array([arr, arr])
    return _json(meta), _npz(arrays)


def npz_nonfinite(meta: dict[str, Any], arrays: dict[str, np.ndarray], rng: Any) -> Files:
    floats = sorted(k for k, v in arrays.items() if v.dtype.kind == "f" and v.size)
    name = floats[int(rng.integers(len(floats)))]
    arr = arrays[name].copy()
    flat = arr.reshape(-1)
    flat[int(rng.integers(flat.size))] = _choice(rng, (math.nan, math.inf, -math.inf))
    arrays[name] = arr
    return _json(meta), _npz(arrays)


def npz_dtype(meta: dict[str, Any], arrays: dict[str, np.ndarray], rng: Any) -> Files:
    name = _array_name(arrays, rng)
    arr = arrays[name]
    kind = _choice(rng, ("str", "complex", "bool", "uint8", "float16", "datetime"))
    if kind == "str":
        arrays[name] = arr.astype(str)
    elif kind == "complex":
        arrays[name] = arr.astype(complex) + 1j
    elif kind == "datetime":
        arrays[name] = np.zeros(arr.shape, dtype="datetime64[s]")
    else:
        arrays[name] = arr.astype(kind)
    return _json(meta), _npz(arrays)


def npz_rank(meta: dict[str, Any], arrays: dict[str, np.ndarray], rng: Any) -> Files:
    name = _array_name(arrays, rng)
    arr = arrays[name]
    how = _choice(rng, ("scalar", "3d", "flat", "transpose", "empty"))
    if how == "scalar":
        arrays[name] = np.array(1.0)
    elif how == "3d":
        arrays[name] = arr.reshape((1, *arr.shape, 1))
    elif how == "flat":
        arrays[name] = arr.reshape(-1)
    elif how == "transpose":
        arrays[name] = arr.T.copy() if arr.ndim == 2 else arr.reshape(1, -1)
    else:
        arrays[name] = np.zeros((0,) + arr.shape[1:], dtype=arr.dtype)
    return _json(meta), _npz(arrays)


def npz_drop(meta: dict[str, Any], arrays: dict[str, np.ndarray], rng: Any) -> Files:
    if rng.random() < 0.7:
        del arrays[_array_name(arrays, rng)]
    else:
        arrays["state.ghost"] = np.zeros(3)
        arrays["surprise"] = np.ones((2, 2))
    return _json(meta), _npz(arrays)


def npz_corrupt(meta: dict[str, Any], arrays: dict[str, np.ndarray], rng: Any) -> Files:
    data = bytearray(_npz(arrays))
    if rng.random() < 0.5:
        data = data[: int(rng.integers(len(data)))]
    else:
        for _ in range(int(rng.integers(1, 16))):
            data[int(rng.integers(len(data)))] = int(rng.integers(256))
    return _json(meta), bytes(data)


def npz_bomb(meta: dict[str, Any], arrays: dict[str, np.ndarray], rng: Any) -> Files:
    """An array entry whose header claims an enormous shape (a few bytes of data)."""
    name = _array_name(arrays, rng)
    rows = int(_choice(rng, (10**9, 10**12, 2**40, 10**15)))
    header = {"descr": "<f8", "fortran_order": False, "shape": (rows, 6)}
    text = repr(header).encode()
    text += b" " * (63 - (len(text) + 10) % 64) + b"\n"
    npy = b"\x93NUMPY\x01\x00" + len(text).to_bytes(2, "little") + text + b"\x00" * 64
    buffer = io.BytesIO(_npz({k: v for k, v in arrays.items() if k != name}))
    with zipfile.ZipFile(buffer, "a") as archive:
        archive.writestr(f"{name}.npy", npy)
    return _json(meta), buffer.getvalue()


RESULT_MUTATIONS: dict[str, ResultMutation] = {
    "json_wrong_type": json_wrong_type,
    "json_delete_key": json_delete_key,
    "json_deep_nest": json_deep_nest,
    "json_truncate": json_truncate,
    "json_garbage": json_garbage,
    "json_bad_number": json_bad_number,
    "state_names": state_names,
    "npz_rows": npz_rows,
    "npz_nonfinite": npz_nonfinite,
    "npz_dtype": npz_dtype,
    "npz_rank": npz_rank,
    "npz_drop": npz_drop,
    "npz_corrupt": npz_corrupt,
    "npz_bomb": npz_bomb,
}


def result_corpus(per_seed: int = 11) -> Iterator[Case]:
    """Every result mutation, ``per_seed`` times on each seed, deterministically."""
    for k, (kind, mutate) in enumerate(RESULT_MUTATIONS.items()):
        for s, (name, json_bytes, npz_bytes) in enumerate(seeds()):
            for i in range(per_seed):
                rng = np.random.default_rng([7, k, s, i])
                meta = json.loads(json_bytes)
                files = mutate(meta, _arrays(npz_bytes), rng)
                yield Case(kind, name, i, pack(*files))
