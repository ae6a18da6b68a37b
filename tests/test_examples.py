"""The example scripts run as documented."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("script", ["threshold_tradeoff.py", "custom_controller.py"])
def test_example_runs(script: str) -> None:
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / script)], capture_output=True, text=True, timeout=300, check=True
    )
    assert out.stdout.strip()
    if script == "threshold_tradeoff.py":
        assert "optimal threshold r*" in out.stdout
    else:
        assert "platoons formed" in out.stdout and "uncoordinated" in out.stdout
