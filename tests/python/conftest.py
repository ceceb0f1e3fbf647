"""The service's tests written in Python share the client's test fixtures."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "client" / "python" / "tests"))

from service_fixtures import instance  # noqa: E402,F401
