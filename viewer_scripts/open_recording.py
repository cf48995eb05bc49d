#!/usr/bin/env python3
"""Open an mjflex recording (.rrd) in the rerun viewer.

    python viewer_scripts/open_recording.py out/fig5.rrd

Without a display (no $DISPLAY / $WAYLAND_DISPLAY) it says so and exits 1: copy the file to a
machine with one, or inspect it here with `rerun rrd print FILE` / `rerun rrd stats FILE`.
"""

import argparse
import subprocess
import sys
from pathlib import Path

from mjflex.recording import has_display


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("file", metavar="FILE.rrd", help="recording written by mjflex")
    args = ap.parse_args()
    path = Path(args.file)
    if not path.is_file():
        print(f"open_recording: no such file: {path}", file=sys.stderr)
        return 2
    if path.suffix != ".rrd":
        print(f"open_recording: not an .rrd recording: {path}", file=sys.stderr)
        return 2
    if not has_display():
        print(f"open_recording: no display here ($DISPLAY and $WAYLAND_DISPLAY are unset); "
              f"open {path} on a machine with one (`rerun {path}`), or inspect it here with "
              f"`rerun rrd stats {path}`", file=sys.stderr)
        return 1
    subprocess.Popen([sys.executable, "-m", "rerun_cli", str(path)])
    print(f"opened {path} in the rerun viewer")
    return 0


if __name__ == "__main__":
    sys.exit(main())
