"""lcm and deformservo's generated LCM types for the tools, under whichever Python runs them.

Debian has no python3-lcm: tools/install-deps.sh puts PyPI's wheel in a venv of its own, and
the build generates the types in build/lcmtypes/python. A tool run as `tools/X.py LOG` (the
system's python3) finds both here, so it needs no PYTHONPATH.
"""

import glob
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
VENV = "/opt/deformservo/venv"


def import_lcm(lcmtypes=None):
    """(lcm, deformservo): from sys.path, else `lcmtypes` or a build tree's types (build/,
    else build-*/) and the venv's lcm. Raises ImportError saying what to run."""
    builds = [REPO / "build"] + sorted(Path(p) for p in glob.glob(str(REPO / "build-*")))
    for d in [lcmtypes] + [b / "lcmtypes" / "python" for b in builds]:
        if d and Path(d).is_dir() and str(d) not in sys.path:
            sys.path.append(str(d))
    try:
        import lcm  # noqa: F401
    except ImportError:
        sys.path.extend(glob.glob(f"{VENV}/lib/python3*/site-packages"))
    try:
        import lcm
        import deformservo
    except ImportError as e:
        raise ImportError(f"reading an LCM log needs lcm and the generated types ({e}); run "
                          "tools/install-deps.sh and build, or pass --lcmtypes "
                          "build/lcmtypes/python") from e
    return lcm, deformservo
