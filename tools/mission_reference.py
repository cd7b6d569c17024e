"""Write docs/missions.md from the schemas in the code (uvms.app.reference.render).

    python tools/mission_reference.py           # write docs/missions.md
    python tools/mission_reference.py --check   # exit 1 if docs/missions.md differs from the code
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uvms.app.reference import render

DOC = Path(__file__).resolve().parents[1] / "docs" / "missions.md"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="compare instead of writing")
    args = p.parse_args(argv)
    text = render()
    if args.check:
        same = DOC.is_file() and DOC.read_text() == text
        print(f"{DOC}: {'up to date' if same else 'differs from the code; run python tools/mission_reference.py'}")
        return 0 if same else 1
    DOC.write_text(text)
    print(f"wrote {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
