"""Where the bundled data live (``data/`` at the top of the repository).

The package is installed editable (``pip install -e .``, as the Makefile does), so the
data folder is found next to the package. ``ENGINELAB_DATA`` overrides it.
"""

from __future__ import annotations

import os
from pathlib import Path

DATA_DIR = Path(os.environ.get("ENGINELAB_DATA", Path(__file__).resolve().parents[1] / "data"))
ENGINES_DIR = DATA_DIR / "engines"
#: The friction-only engine file to fill in (``enginelab engines --template``).
ENGINE_TEMPLATE = ENGINES_DIR / "templates" / "friction_only.toml"
MAPS_DIR = DATA_DIR / "maps"
TRACES_DIR = DATA_DIR / "traces"
STUDIES_DIR = DATA_DIR / "studies"
