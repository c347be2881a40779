"""``sledyne report STUDY|DIR``: print a study's tables again, from the archive."""

from __future__ import annotations

from pathlib import Path

from cli.main import UserError
from cli.study import DEFAULT_DATA_DIR, archive_dir, open_archive, report


def register(sub) -> None:
    p = sub.add_parser("report", help="print a study's summary tables again")
    p.add_argument("study", help="study id, or an archive directory (its newest study)")
    p.add_argument(
        "--out",
        default=None,
        help=f"archive directory for a study id (default: SLEDYNE_DATA_DIR, else {DEFAULT_DATA_DIR})",
    )
    p.add_argument("--json", action="store_true", help="print the tables as one JSON object")
    p.set_defaults(run=run)


def resolve_study(arg: str, out: str):
    """(archive, study id) for a study id in ``out``, or for the newest study of directory ``arg``."""
    from archive.store import NotFoundError

    if Path(arg).is_dir():
        archive = open_archive(arg)
        studies = archive.list_studies().items
        if not studies:
            archive.close()
            raise UserError(f"{arg}: the archive holds no study")
        return archive, studies[-1].id
    if not arg.isdigit():
        raise UserError(f"{arg!r} is neither a study id nor an archive directory")
    archive = open_archive(out)
    try:
        archive.get_study(int(arg))
    except NotFoundError:
        archive.close()
        raise UserError(f"no study {arg} in {out}") from None
    return archive, int(arg)


def run(args) -> int:
    archive, study_id = resolve_study(args.study, archive_dir(args.out))
    try:
        return report(archive, study_id, as_json=args.json)
    finally:
        archive.close()
