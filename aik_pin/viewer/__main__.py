"""``python -m aik_pin.viewer docs``: regenerate the viewer screenshots."""

from .command import main

raise SystemExit(main())
