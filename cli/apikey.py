"""``sledyne apikey``: create, list and revoke the API keys that writing to the HTTP API needs.

    sledyne apikey create OWNER [--read-only]    prints the key once; only its hash is stored
    sledyne apikey list
    sledyne apikey revoke PREFIX                 the sk_<prefix>_… part that ``list`` shows

The keys live in the archive's database (``SLEDYNE_DATABASE_URL``, or the SQLite file in
``--data``/``SLEDYNE_DATA_DIR``), so every API process that shares the archive knows them — and
only those: a key made against another archive is unknown to the server (401). ``create`` says
which archive it wrote to, and warns when that archive was empty (no keys, models or studies):
most likely not the one a server is using.
"""

from __future__ import annotations

import sys

from cli.main import UserError


def register(sub) -> None:
    p = sub.add_parser("apikey", help="create, list and revoke API keys for the HTTP API")
    p.add_argument(
        "--data", metavar="DIR", help="result archive directory (default: SLEDYNE_DATA_DIR or ./sledyne-data)"
    )
    actions = p.add_subparsers(dest="action", required=True, metavar="ACTION")
    create = actions.add_parser("create", help="a new key for OWNER (printed once)")
    create.add_argument("owner", help="who the key is for (owns what it uploads and submits)")
    create.add_argument("--read-only", action="store_true", help="a key that may only read")
    actions.add_parser("list", help="every key: prefix, owner, scope, times (never the key)")
    revoke = actions.add_parser("revoke", help="revoke a key by its prefix")
    revoke.add_argument("prefix", help="sk_<prefix> or <prefix>")
    p.set_defaults(run=run)


_EMPTY_WARNING = (
    "warning: this archive had no keys, models or studies: it is new. A server reads its keys from its own\n"
    "archive, so if `sledyne serve` runs with another SLEDYNE_DATA_DIR or SLEDYNE_DATABASE_URL this key is\n"
    "unknown there (401). Run `sledyne apikey create` with the server's settings (or --data DIR)."
)


def _where(settings) -> str:
    """The archive's database, a URL's password hidden."""
    from sqlalchemy.engine import make_url

    return make_url(settings.database_url).render_as_string(hide_password=True)


def _is_empty(archive) -> bool:
    from api import keys

    return (
        not keys.list_keys(archive.engine)
        and not archive.list_models(limit=1).items
        and not (archive.list_studies(limit=1).items)
    )


def run(args) -> int:
    from pathlib import Path

    from api import keys
    from archive.settings import ArchiveSettings
    from archive.store import Archive

    settings = ArchiveSettings(data_dir=Path(args.data)) if args.data else ArchiveSettings()
    with Archive.open(settings) as archive:
        where = _where(settings)
        if args.action == "create":
            empty = _is_empty(archive)
            try:
                key, info = keys.create_key(archive.engine, args.owner, "read" if args.read_only else "write")
            except ValueError as exc:
                raise UserError(str(exc)) from None
            print(key)
            print(f"key sk_{info.prefix}_… for {info.owner} ({info.scope}); it is not shown again", file=sys.stderr)
            print(f"stored in the archive {where}", file=sys.stderr)
            if empty:
                print(_EMPTY_WARNING.format(where=where), file=sys.stderr)
        elif args.action == "list":
            for k in keys.list_keys(archive.engine):
                state = f"revoked {k.revoked_at:%Y-%m-%d %H:%M}" if k.revoked_at else "active"
                used = f"{k.last_used_at:%Y-%m-%d %H:%M}" if k.last_used_at else "never"
                print(
                    f"sk_{k.prefix}_…  {k.owner:<20} {k.scope:<6} created {k.created_at:%Y-%m-%d %H:%M}  used {used}  {state}"
                )
        elif not keys.revoke(archive.engine, args.prefix):
            raise UserError(f"no active key {args.prefix}")
    return 0
