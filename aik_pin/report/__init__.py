"""``aik-pin reproduce``: the paper's experiments, extra studies and the report.

- :mod:`.cases` — which runs (paper files, printed forms, matched poles, sweeps, dt check);
- :mod:`.runner` — runs them in a process pool and writes ``REPORT.md`` and figures;
- :mod:`.sections`, :mod:`.conclusions`, :mod:`.format` — the report's text and tables;
- :mod:`.paper_data` — the numbers the paper publishes, quoted for comparison.

The report draws figures: importing this package needs the ``plot`` extra (matplotlib);
the MuJoCo section runs when the ``mujoco`` extra is installed.
"""

from ..extras import require

require("matplotlib", "plot", "aik-pin reproduce")  # its figures
from .runner import DOCS, reproduce, reproduce_command, update_docs  # noqa: E402

__all__ = ["DOCS", "reproduce", "reproduce_command", "update_docs"]
