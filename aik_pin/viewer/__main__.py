"""``python -m aik_pin.viewer docs``: regenerate the viewer screenshots."""

import sys

from ..errors import MissingExtra
from ..extras import require

try:
    require("meshcat", "viewer", "the meshcat viewer")
except MissingExtra as exc:
    print(f"python -m aik_pin.viewer: error: {exc}", file=sys.stderr)
    raise SystemExit(2) from None

from .command import main  # noqa: E402

raise SystemExit(main())
