"""`warpgel info`: versions and devices."""

from __future__ import annotations


def register(sub):
    p = sub.add_parser("info", help="print warpgel and Warp versions and the available devices")
    p.set_defaults(func=run)


def run(args) -> int:
    import warp as wp

    from .. import __version__
    from ..device import cuda_note, init

    init()
    print(f"warpgel {__version__}")
    print(f"warp {wp.config.version}")
    for d in wp.get_devices():
        print(f"device {d.alias}: {d.name}")
    why = "" if wp.is_cuda_available() else cuda_note()
    print(f"cuda available: {wp.is_cuda_available()}{f' ({why})' if why else ''}")
    return 0
