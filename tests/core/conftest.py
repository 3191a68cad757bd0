"""The structure tests share :mod:`sourcegraph`, which sits beside them."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
