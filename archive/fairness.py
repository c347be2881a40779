"""Fair claiming: which queued run a worker takes next when several owners have work queued.

A study is dispatched as a few Celery messages, and a message used to claim only its own study's
runs, for a whole task budget. Behind one owner's big study (``study_parallelism`` messages, each
minutes long) a second owner's one-chunk study waited for all of them. Now every work message claims
from the whole database queue, one run at a time, choosing the owner each time
(``Archive.claim_fair``):

1. the owners with queued runs in live studies, each with its oldest queued run (its *head*: an
   owner's studies are served oldest run first, as before);
2. fewest runs running first — a worker slot goes to the owner holding the fewest, so two owners
   sharing two slots get one each;
3. then the owner this worker process served least recently (``Turns``) — round robin where the
   running counts tie, as they always do with one worker process, which has nothing running when
   it claims;
4. then the oldest head (submission order).

So a second owner's chunk is claimed at the next claim of any worker, within one chunk's time,
however many messages the first owner's study has in the broker. The scheduler's state is the
database's (queued and running runs) and a counter per worker process: nothing to lose when Redis
or a worker restarts, and nothing that changes a run's inputs or seed, so a study's numbers are the
same however its chunks are interleaved. A run shared by two owners' studies is the head of both.
Studies made without a key (the CLI, the local viewer) are one owner, ``None``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from archive.records import RunStatus, StudyRecord, StudyStatus
from archive.rows import study_record
from archive.tables import Run, Study, StudyRunLink

Owner = str | None
LIVE_STUDY = (StudyStatus.QUEUED.value, StudyStatus.RUNNING.value)


@dataclass
class Turns:
    """When this worker process last served each owner: a claim counter, not a clock (ties of
    running counts are broken by it; a restarted worker starts with every owner on equal terms)."""

    served: dict[Owner, int] = field(default_factory=dict)
    claims: int = 0

    def serve(self, owner: Owner) -> None:
        self.claims += 1
        self.served[owner] = self.claims


def fair_order(heads: Mapping[Owner, int], running: Mapping[Owner, int], served: Mapping[Owner, int]) -> list[Owner]:
    """The owners with queued work, in the order to try them (see the module docstring): fewest
    running, least recently served (never served first), oldest head."""
    return sorted(heads, key=lambda owner: (running.get(owner, 0), served.get(owner, 0), heads[owner]))


def queue_heads(s: Session) -> dict[Owner, int]:
    """Each owner's oldest queued run among its live studies."""
    stmt = (
        select(Study.owner, func.min(Run.id))
        .join(StudyRunLink, StudyRunLink.study_id == Study.id)
        .join(Run, Run.id == StudyRunLink.run_id)
        .where(Study.status.in_(LIVE_STUDY), Run.status == RunStatus.QUEUED.value)
        .group_by(Study.owner)
    )
    return {owner: run_id for owner, run_id in s.execute(stmt)}


def running_by_owner(s: Session) -> dict[Owner, int]:
    """Runs being computed, per owner of a study they belong to (of any status: a canceled study's
    run still holds its worker until its next heartbeat)."""
    stmt = (
        select(Study.owner, func.count(func.distinct(Run.id)))
        .join(StudyRunLink, StudyRunLink.study_id == Study.id)
        .join(Run, Run.id == StudyRunLink.run_id)
        .where(Run.status == RunStatus.RUNNING.value)
        .group_by(Study.owner)
    )
    return {owner: n for owner, n in s.execute(stmt)}


def studies_of_runs(s: Session, run_ids: Iterable[int]) -> list[int]:
    """The studies these runs belong to (a worker that computed them publishes the finished ones'
    reduce steps)."""
    ids = sorted(set(run_ids))
    if not ids:
        return []
    stmt = select(StudyRunLink.study_id).where(StudyRunLink.run_id.in_(ids)).distinct()
    return sorted(s.scalars(stmt))


def live_studies_of(s: Session, owner: Owner) -> list[StudyRecord]:
    """The owner's queued and running studies (what its quota counts)."""
    who = Study.owner.is_(None) if owner is None else Study.owner == owner
    rows = s.scalars(select(Study).where(who, Study.status.in_(LIVE_STUDY)).order_by(Study.id))
    return [study_record(row) for row in rows]
