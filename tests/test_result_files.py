"""Tests of result files that were cut, edited or crafted (:mod:`aik_pin.sim.result_file`):
``TrackingResult.load`` and ``aik-pin view --result`` refuse each with a ``ResultFileError``.

The error names the field; no other error (RecursionError, AttributeError, TypeError,
MemoryError) and no hang.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import THREE_LINK_Q0

from aik_pin import TIK, Arm, ResultFileError, TrackingResult, track
from aik_pin import trajectories as tr
from aik_pin.cli import main

Meta = dict[str, Any]
Arrays = dict[str, np.ndarray]


@pytest.fixture(scope="module")
def saved(three_link: Arm, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A good result on disk, 101 samples (the stem of its two files)."""
    law = TIK(Kp=450.0, Kd=450.0)
    res = track(
        three_link, tr.preset("paper-three-link"), law, q0=THREE_LINK_Q0, duration=0.1, dt=1e-3
    )
    stem = tmp_path_factory.mktemp("good") / "run"
    res.save(stem)
    return stem


def _copy(saved: Path, tmp_path: Path, meta_edit: Callable[[Meta], None] | None = None,
          arrays_edit: Callable[[Arrays], None] | None = None) -> Path:  # fmt: skip
    meta = json.loads(saved.with_suffix(".json").read_text())
    with np.load(saved.with_suffix(".npz")) as npz:
        arrays = {k: npz[k] for k in npz.files}
    if meta_edit is not None:
        meta_edit(meta)
    if arrays_edit is not None:
        arrays_edit(arrays)
    stem = tmp_path / "bad"
    (tmp_path / "bad.json").write_text(json.dumps(meta))
    np.savez(tmp_path / "bad.npz", **arrays)
    return stem


def _set(key: str, value: Any) -> Callable[[Meta], None]:
    def edit(meta: Meta) -> None:
        target = meta
        *path, last = key.split(".")
        for part in path:
            target = target[part]
        target[last] = value

    return edit


def _t_longer(arrays: Arrays) -> None:  # t with 1001 rows, q with 101
    arrays["t"] = np.arange(1001) * 1e-3


def _short_q(arrays: Arrays) -> None:
    arrays["q"] = arrays["q"][:10]


def _nan_q(arrays: Arrays) -> None:
    arrays["q"] = arrays["q"].copy()
    arrays["q"][5, 1] = np.nan


def _nan_error(arrays: Arrays) -> None:
    arrays["error"] = arrays["error"].copy()
    arrays["error"][-1, 0] = np.inf


def _q_as_text(arrays: Arrays) -> None:
    arrays["q"] = np.array(["a"] * arrays["t"].size)


def _unreachable_floats(arrays: Arrays) -> None:
    arrays["unreachable"] = np.zeros(arrays["t"].size)


def _t_backwards(arrays: Arrays) -> None:
    arrays["t"] = arrays["t"][::-1].copy()


# (case, edit of the sidecar, edit of the arrays, what the message must name)
CASES: list[tuple[str, Any, Any, str]] = [
    ("t 1001 rows, q 101", None, _t_longer, "'q'"),
    ("q 10 rows", None, _short_q, "'q'"),
    ("NaN in q, success true", None, _nan_q, "'q'"),
    ("inf in error, success true", None, _nan_error, "'error'"),
    ("q of strings", None, _q_as_text, "'q'"),
    ("unreachable of floats", None, _unreachable_floats, "'unreachable'"),
    ("t backwards", None, _t_backwards, "'t'"),
    ("success a string", _set("success", "false"), None, "'success'"),
    ("success a number", _set("success", 1), None, "'success'"),
    ("within a string", _set("limits.within", "false"), None, "'limits.within'"),
    (
        "saturated_fraction short",
        _set("limits.saturated_fraction", [0.0]),
        None,
        "'limits.saturated_fraction'",
    ),  # fmt: skip
    ("metrics a list", _set("metrics", []), None, "'metrics'"),
    ("metrics.IAE wrong length", _set("metrics.IAE", [1.0]), None, "'metrics.IAE'"),
    (
        "metrics.IAE null, success true",
        _set("metrics.IAE", [None, 0.0, 0.0]),
        None,
        "'metrics.IAE'",
    ),  # fmt: skip
    ("axes a number", _set("axes", 5), None, "'axes'"),
    ("axes of 2", _set("axes", ["x", "y"]), None, "'units'"),
    ("dt a string", _set("dt", "0.001"), None, "'dt'"),
    ("dt negative", _set("dt", -1.0), None, "'dt'"),
    ("dt huge integer", _set("dt", 10**400), None, "'dt'"),
    ("law a list", _set("law", ["tik"]), None, "'law'"),
    ("options a string", _set("options", "x"), None, "'options'"),
    ("uncertainty of strings", _set("uncertainty", ["x"]), None, "'uncertainty'"),
    (
        "uncertainty at a string",
        _set("uncertainty", [{"kind": "scale", "at": "x"}]),
        None,
        "'uncertainty[0].at'",
    ),  # fmt: skip
    ("state_names a string", _set("state_names", "s"), None, "'state_names'"),
    ("state without its array", _set("state_names", ["s"]), None, "'state.s'"),
    ("unknown key", _set("extra", 1), None, "'extra'"),
    ("warnings a string", _set("warnings", "x"), None, "'warnings'"),
]


@pytest.mark.parametrize(("case", "meta_edit", "arrays_edit", "named"), CASES,
                         ids=[c[0] for c in CASES])  # fmt: skip
def test_malformed_fields_raise_result_file_error_naming_the_field(
    saved: Path, tmp_path: Path, case: str, meta_edit: Any, arrays_edit: Any, named: str
) -> None:
    stem = _copy(saved, tmp_path, meta_edit, arrays_edit)
    with pytest.raises(ResultFileError) as info:
        TrackingResult.load(stem)
    assert named in str(info.value), (case, str(info.value))


def test_a_good_result_still_loads(saved: Path, tmp_path: Path) -> None:
    loaded = TrackingResult.load(_copy(saved, tmp_path))
    assert loaded.steps == 101 and loaded.success is True and loaded.within_limits is True


def test_a_diverged_result_may_hold_nan_metrics(saved: Path, tmp_path: Path) -> None:
    """``null`` metrics are how a diverged run is saved: they load as nan."""

    def diverged(meta: Meta) -> None:
        meta["success"] = False
        meta["metrics"]["ISE"] = [None, 1.0, 2.0]

    loaded = TrackingResult.load(_copy(saved, tmp_path, diverged))
    assert np.isnan(loaded.metrics["ISE"][0])


def test_deeply_nested_sidecar_is_a_result_file_error(saved: Path, tmp_path: Path) -> None:
    stem = _copy(saved, tmp_path)
    meta = (tmp_path / "bad.json").read_text()
    for depth in (100_000, 500):
        nested = "[" * depth + "]" * depth
        (tmp_path / "bad.json").write_text(meta[:-1] + f', "options2": {nested}}}')
        with pytest.raises(ResultFileError, match="nested"):
            TrackingResult.load(stem)


def _npz_with_header(path: Path, shape: tuple[int, ...], descr: str = "<f8") -> None:
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": descr, "fortran_order": False, "shape": shape}
    )
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("t.npy", header.getvalue() + b"\0" * 64)


def test_an_array_header_announcing_terabytes_is_refused_before_allocating(
    saved: Path, tmp_path: Path
) -> None:
    stem = _copy(saved, tmp_path)
    _npz_with_header(tmp_path / "bad.npz", (10**12,))
    with pytest.raises(ResultFileError, match="MiB"):
        TrackingResult.load(stem)


def test_an_array_of_objects_is_refused(saved: Path, tmp_path: Path) -> None:
    stem = _copy(saved, tmp_path)
    _npz_with_header(tmp_path / "bad.npz", (3,), descr="|O")
    with pytest.raises(ResultFileError, match="'t'"):
        TrackingResult.load(stem)


@pytest.mark.parametrize(("case", "meta_edit", "arrays_edit", "named"),
                         [CASES[0], CASES[2], CASES[7], CASES[9], CASES[22]],
                         ids=[CASES[i][0] for i in (0, 2, 7, 9, 22)])  # fmt: skip
def test_view_refuses_a_malformed_result_in_one_line(
    saved: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    case: str,
    meta_edit: Any,
    arrays_edit: Any,
    named: str,
) -> None:
    stem = _copy(saved, tmp_path, meta_edit, arrays_edit)
    code = main(["view", "--result", str(stem), "--html", str(tmp_path / "page.html")])
    err = capsys.readouterr().err
    assert code == 2, (case, err)
    assert len(err.strip().splitlines()) == 1 and named in err, err
    assert not (tmp_path / "page.html").exists()


# ----------------------------------------------------------------------- not regular files
LOAD = """
import sys
from aik_pin import ResultFileError, TrackingResult
for stem in sys.argv[1:]:
    try:
        TrackingResult.load(stem)
        print("loaded")
    except ResultFileError as exc:
        print(exc)
"""


def _in_a_process(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    """Run python with ``args`` in a child that must end within 60 s (a FIFO blocks) and
    may map at most 8 GiB (``/dev/zero`` reads without end)."""
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (8 << 30, 8 << 30))

    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    try:
        return subprocess.run(
            [sys.executable, *args],
            capture_output=True,
            text=True,
            cwd=cwd,
            timeout=60,
            env=env,
            preexec_fn=limit,  # noqa: PLW1509 - no threads in the test process's fork here
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"python {' '.join(args[:3])} hung on a file that is not a regular file")


def _not_regular(saved: Path, folder: Path, which: str, kind: str) -> Path:
    folder.mkdir()
    stem = _copy(saved, folder)
    path = folder / f"bad.{which}"
    path.unlink()
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "directory":
        path.mkdir()
    else:
        path.symlink_to("/dev/zero")
    return stem


@pytest.mark.slow
def test_result_files_that_are_not_regular_files_neither_hang_load_nor_view(
    saved: Path, tmp_path: Path
) -> None:
    stems = [
        _not_regular(saved, tmp_path / f"{which}-{kind}", which, kind)
        for which in ("json", "npz")
        for kind in ("fifo", "directory", "device")
    ]
    proc = _in_a_process(["-c", LOAD, *map(str, stems)], tmp_path)
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == len(stems), proc.stdout + proc.stderr
    for stem, line in zip(stems, lines, strict=True):
        assert "not a regular file" in line, (stem, line)
    for stem in (stems[0], stems[5]):  # a FIFO sidecar, /dev/zero as the arrays
        args = ["-m", "aik_pin.cli", "view", "--result", str(stem), "--html", "p.html"]
        proc = _in_a_process(args, tmp_path)
        assert proc.returncode == 2, proc.stderr
        [line] = proc.stderr.strip().splitlines()
        assert line.startswith("aik-pin: error: ") and "not a regular file" in line, line


def test_a_sidecar_over_the_size_cap_is_refused(
    saved: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from aik_pin.sim import result_file

    stem = _copy(saved, tmp_path)
    monkeypatch.setattr(result_file, "TEXT_LIMIT", 1000)
    with pytest.raises(ResultFileError, match="larger than"):
        TrackingResult.load(stem)
