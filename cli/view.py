"""``sledyne view``: serve the browser viewer (viser) on a result archive or the HTTP API.

The viewer shows the sled model, its modes (animated), a study's rides (histories, peaks), the
inertial load cases' deformed shapes, the study's tables and distributions, and a form to submit
a new study (docs/viewer.md). It binds to 127.0.0.1 by default: viser has no authentication, so
serving wider (``--host 0.0.0.0``) belongs behind a proxy that has it.
"""

from __future__ import annotations

from pathlib import Path

from cli.main import UserError

DEFAULT_DATA_DIR = "./sledyne-data"


def register(sub) -> None:
    p = sub.add_parser("view", help="serve the browser viewer: model, modes, rides, deformations, studies")
    p.add_argument("--host", default="127.0.0.1", help="interface to bind (default 127.0.0.1, this machine only)")
    p.add_argument("--port", type=int, default=8080, help="port (default 8080; the next free one if taken)")
    source = p.add_mutually_exclusive_group()
    source.add_argument("--data", metavar="DIR", help=f"result archive directory (default {DEFAULT_DATA_DIR})")
    source.add_argument(
        "--api", metavar="URL", help="the sledyne HTTP API instead of an archive, e.g. http://127.0.0.1:8000"
    )
    p.set_defaults(run=run)


def run(args) -> int:
    if not 0 <= args.port <= 65535:
        raise UserError(f"--port {args.port}: not a port number")
    if args.api and not args.api.startswith(("http://", "https://")):
        raise UserError(f"--api {args.api}: give an http:// or https:// URL")
    data_dir = None if args.api else check_data_dir(args.data)
    from web.app import serve

    serve(args.host, args.port, data_dir=data_dir, api_url=args.api)
    return 0


def check_data_dir(given: str | None) -> str:
    """The archive directory to open: ``--data`` must name an existing directory (a missing one is a
    typo far more often than a wish for a new, empty archive); without ``--data`` the default
    ./sledyne-data is opened, and started empty when absent — said, not silently."""
    path = Path(given or DEFAULT_DATA_DIR)
    if path.is_dir():
        return str(path)
    if path.exists():
        raise UserError(f"--data {given or path}: is a file, not an archive directory")
    if given:
        raise UserError(
            f"--data {given}: no such directory (an archive is a directory that `sledyne study --out DIR` "
            f"fills; leave --data out to open {DEFAULT_DATA_DIR})"
        )
    print(f"sledyne view: no archive at {path} yet: starting an empty one there", flush=True)
    return str(path)
