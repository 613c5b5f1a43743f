"""Shared by the import-hygiene tests: what a fresh interpreter has loaded after some code."""

import json
import subprocess
import sys

#: Design-time libraries the robot-PC packages must not pull in (DESIGN.md).
HEAVY = ("casadi", "control", "scipy", "matplotlib", "cv2")


def loaded_after(code: str, modules=HEAVY) -> list[str]:
    """Run ``code`` in a fresh interpreter; the names of ``modules`` then in ``sys.modules``."""
    probe = (f"{code}\nimport json as _j, sys as _s\n"
             f"print(_j.dumps([m for m in {tuple(modules)!r} if m in _s.modules]))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])
