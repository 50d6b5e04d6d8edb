"""``hpam replay FILE``: open a recording in the Rerun viewer shipped with rerun-sdk."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

from .. import add_command


def add_parser(sub) -> None:
    p = add_command(sub, "replay")
    p.add_argument("file", help="recording (.rrd)")
    p.set_defaults(func=run)


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or (
        sys.platform in ("darwin", "win32")
    )


RRD_MAGIC = b"RRF"  # an .rrd file starts with RRF0/RRF2 (the format version after it)


def check_recording(path: Path) -> None:
    """``ValueError`` unless ``path`` is a readable file that starts like an .rrd recording."""
    if path.is_dir():
        raise ValueError(f"{str(path)!r} is a directory, not a recording (.rrd file)")
    if not path.exists():
        raise ValueError(f"file {str(path)!r} does not exist")
    try:
        with open(path, "rb") as f:
            head = f.read(len(RRD_MAGIC))
    except OSError as exc:
        raise ValueError(f"cannot read {str(path)!r}: {exc.strerror or exc}") from None
    if head != RRD_MAGIC:
        raise ValueError(f"{str(path)!r} is not a Rerun recording (an .rrd file starts with "
                         f"{RRD_MAGIC.decode()})")


def run(args: argparse.Namespace) -> int:
    path = Path(args.file)
    check_recording(path)
    exe = Path(sys.executable).with_name("rerun")  # the viewer CLI that rerun-sdk installs
    cmd = ([str(exe)] if exe.is_file() else [sys.executable, "-m", "rerun"]) + [str(path)]
    if not has_display():  # an error, as hpam view's: the viewer was asked for and not shown
        raise ValueError(f"no display here (DISPLAY/WAYLAND_DISPLAY unset): run 'rerun {path}' on "
                         f"a machine with a screen, or serve it to a browser from here with "
                         f"'{' '.join(cmd)} --serve-web'")
    return subprocess.call(cmd)
