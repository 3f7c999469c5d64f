"""Running the headless-Chromium checks of tests/browser/ (playwright-core from npm, Debian's chromium).

Tests call :func:`run_check`; it skips the test with a reason when node, chromium or playwright-core is not
installed (``.ci/run`` installs them: ``apt-get install chromium``, ``npm ci`` in tests/browser).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

BROWSER = Path(__file__).resolve().parent / "browser"
CHROMIUM = os.environ.get("SEGUE_CHROMIUM", "/usr/bin/chromium")


def missing() -> str | None:
    """Why the browser checks cannot run here, or None."""
    if shutil.which("node") is None:
        return "node is not installed"
    if not Path(CHROMIUM).exists():
        return f"chromium not found at {CHROMIUM} (apt-get install chromium, or set SEGUE_CHROMIUM)"
    if not (BROWSER / "node_modules" / "playwright-core").is_dir():
        return "playwright-core not installed (npm ci in tests/browser)"
    return None


def run_check(script: str, *arguments: str, timeout: float = 120.0) -> dict:
    """Run ``tests/browser/<script>`` with ``arguments`` and return the JSON it prints."""
    reason = missing()
    if reason:
        pytest.skip(reason)
    completed = subprocess.run(
        ["node", str(BROWSER / script), *arguments], cwd=BROWSER, capture_output=True, text=True, timeout=timeout
    )
    assert completed.returncode == 0, f"{script} failed:\n{completed.stderr}"
    return json.loads(completed.stdout)
