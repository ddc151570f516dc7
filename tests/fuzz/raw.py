"""Pinocchio's URDF parser with no aik_pin check in front (imports only Pinocchio)."""

from __future__ import annotations

import pinocchio as pin


def check_pinocchio(payload: bytes, frame: str = "") -> tuple[str, str]:
    """Hand the raw document to ``pin.buildModelFromXML``; ``("ok", "")`` if it builds."""
    text = payload.decode("utf-8", errors="replace")
    try:
        pin.buildModelFromXML(text)
    except Exception as exc:  # noqa: BLE001 - any Python-level error is an orderly refusal
        return f"error:{type(exc).__name__}", str(exc)[:200]
    return "ok", ""
