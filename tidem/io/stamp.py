"""The stamp a result file carries: the tidem version, the date (UTC) and the machine it
was measured on, so that the tables made from it (docs/tables.py) say when and where."""
from __future__ import annotations

import datetime
import os
import platform

from tidem import __version__


def measured() -> dict:
    """{"version", "date" (YYYY-MM-DD, UTC), "cpus", "machine"} of this process."""
    return {"version": __version__, "date": datetime.datetime.now(datetime.timezone.utc).date().isoformat(),
            "cpus": os.cpu_count(), "machine": platform.machine()}
