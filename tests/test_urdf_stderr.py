"""Tests of urdfdom's own lines ("Error: ... at line 607 in ...joint.cpp"): they stay off the
terminal and come back inside the one-line :class:`~aik_pin.errors.InvalidURDF` message."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import pytest

import aik_pin
from aik_pin.errors import InvalidURDF

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = Path(sys.executable).with_name("aik-pin")

#: A revolute joint without <limit>: urdfdom prints two errors and Pinocchio refuses it.
NO_LIMITS = (
    '<robot name="r"><link name="base"/><link name="l1"/>'
    '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
    '<axis xyz="0 0 1"/></joint></robot>'
)
URDFDOM_SAYS = "Joint [j1] is of type REVOLUTE but it does not specify limits"


def test_the_message_holds_what_urdfdom_printed() -> None:
    with pytest.raises(InvalidURDF) as info:
        aik_pin.load_arm(NO_LIMITS)
    message = str(info.value)
    assert "\n" not in message
    assert URDFDOM_SAYS in message and "joint.cpp" in message


def test_python_stderr_is_not_captured_after_a_load() -> None:
    """fd 2 is restored: what Python and C write afterwards reaches stderr again."""
    code = textwrap.dedent(
        f"""
        import os, sys, aik_pin
        try:
            aik_pin.load_arm({NO_LIMITS!r})
        except aik_pin.errors.InvalidURDF as exc:
            print("refused:", exc)
        sys.stderr.write("python after\\n"); sys.stderr.flush()
        os.write(2, b"fd after\\n")
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == "python after\nfd after\n"
    assert URDFDOM_SAYS in proc.stdout


def test_concurrent_loads_each_get_their_own_message() -> None:
    messages: list[str] = []

    def load() -> None:
        try:
            aik_pin.load_arm(NO_LIMITS)
        except InvalidURDF as exc:
            messages.append(str(exc))

    threads = [threading.Thread(target=load) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(messages) == 4
    assert all(m.count(URDFDOM_SAYS) == 1 for m in messages)


def test_the_cli_prints_one_line(tmp_path: Path) -> None:
    assert ROOT not in tmp_path.parents
    (tmp_path / "arm.urdf").write_text(NO_LIMITS)
    (tmp_path / "bad.toml").write_text(
        textwrap.dedent(
            """\
            name = "bad"
            [robot]
            urdf = "arm.urdf"
            frame = "l1"
            task = "position"
            [trajectory]
            type = "circle-relative"
            radius = 0.1
            period = 2.0
            [simulation]
            duration = 0.1
            dt = 1e-3
            [[controller]]
            law = "clik"
            K = 10.0
            """
        )
    )
    proc = subprocess.run(
        [str(SCRIPT), "run", "bad.toml"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("aik-pin: error: ") and URDFDOM_SAYS in lines[0]
