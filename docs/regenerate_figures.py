"""Regenerate the examples' figures shown in the manual.

Runs every script in ``examples/`` with a scratch output folder (as the tests do)
and copies the PNG it writes into ``docs/_static/examples/``. Run it after changing
an example: ``python docs/regenerate_figures.py``.
"""

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEST = ROOT / "docs" / "_static" / "examples"


def main() -> int:
    DEST.mkdir(parents=True, exist_ok=True)
    for script in sorted((ROOT / "examples").glob("*.py")):
        with tempfile.TemporaryDirectory() as tmp:
            subprocess.run([sys.executable, str(script), tmp], check=True, stdout=subprocess.DEVNULL)
            for png in Path(tmp).glob("*.png"):
                shutil.copy(png, DEST / png.name)
                print(f"{script.name}: {png.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
