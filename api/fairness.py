"""Per-owner limits at submit: a rate limit on submissions and a quota of work in the queue.

(Interleaving owners' chunks is the workers' business: ``archive.fairness``.)

* **Rate limit** (``SLEDYNE_SUBMIT_RATE`` per ``SLEDYNE_SUBMIT_RATE_WINDOW_S``): submissions — ``POST
  /studies`` and ``POST /studies/{id}/rerun`` — per owner, counted in Redis (the service's broker), so
  every API process counts into the same window. A **fixed window**: the count of the window
  ``floor(now / window)`` is one ``INCR`` (with its ``EXPIRE``) in a MULTI/EXEC; beyond the limit the
  request is a 429 with ``Retry-After`` = the seconds until the window ends. A fixed window lets an
  owner send up to twice the limit across a window boundary, which is fine for protection from a
  runaway script and costs one round trip. Counting happens before the body is read, so a refused
  request costs the API nothing; refused requests count too, so hammering does not open the window
  sooner. When Redis cannot be reached the limit is not enforced (logged): submissions stay possible
  while the broker is down, as they always were (the database holds the study, the recovery pass
  publishes it).
* **Quota** (``SLEDYNE_RIDE_QUOTA``): the rides an owner may have queued or running — the rides not
  yet ridden of its queued and running studies (a study's rides: cases × realizations). A submission
  (or a re-run) that would take the owner past it is a 429 naming the quota and the owner's usage,
  with a ``Retry-After`` to try again once some of that work is done; a study larger than the whole
  quota can never fit and is a 422 naming ``realizations``. Checked at submit, not under a lock: two
  submissions of one owner at the same instant may together pass it by one study.

Both refusals are problem documents (``urn:sledyne:problem:rate-limited``, ``…:quota-exceeded``).
"""

from __future__ import annotations

import hashlib
import logging
import math
import time
from collections.abc import Callable

from api.jobs import total_rides
from api.problems import Problem, invalid_field
from api.settings import ApiSettings
from archive.records import StudyRecord
from archive.store import Archive

log = logging.getLogger(__name__)

RATE_KEY = "sledyne:submit-rate:"  # + the owner's hash + ":" + the window's index
QUOTA_RETRY_AFTER_S = 30  # a quota frees up as the owner's work is done: a poll's pace, not a promise
_WARN_EVERY_S = 60.0


class SubmitRate:
    """The per-owner submission rate limit, counted in Redis (see the module docstring)."""

    def __init__(self, settings: ApiSettings, clock: Callable[[], float] = time.time):
        import redis

        self.limit, self.window_s, self.clock = settings.submit_rate, settings.submit_rate_window_s, clock
        # Short timeouts: an unreachable Redis must not hold a submission up.
        self.redis = redis.Redis.from_url(settings.broker_url, socket_timeout=0.5, socket_connect_timeout=0.5)
        self._warned_at = -math.inf

    def check(self, owner: str) -> None:
        """Count one submission of ``owner``; a 429 problem with ``Retry-After`` beyond the limit."""
        if self.limit <= 0:
            return
        now = self.clock()
        window = math.floor(now / self.window_s)
        count = self._count(f"{RATE_KEY}{_owner_key(owner)}:{window}")
        if count is not None and count > self.limit:
            retry_after = max(1, math.ceil((window + 1) * self.window_s - now))
            raise rate_limited(owner, self.limit, self.window_s, retry_after)

    def _count(self, key: str) -> int | None:
        import redis

        try:
            with self.redis.pipeline(transaction=True) as pipe:
                pipe.incr(key)
                pipe.expire(key, math.ceil(self.window_s) + 1)  # the window's count outlives it by a second
                count, _ = pipe.execute()
            return int(count)
        except redis.RedisError as exc:
            self._warn(exc)
            return None

    def _warn(self, exc: Exception) -> None:
        if time.monotonic() - self._warned_at >= _WARN_EVERY_S:
            self._warned_at = time.monotonic()
            log.warning("submission rate limit not enforced, Redis unreachable: %s", exc)


def _owner_key(owner: str) -> str:
    """Owner names are free text: the Redis key holds their hash."""
    return hashlib.sha256(owner.encode()).hexdigest()[:32]


def rate_limited(owner: str, limit: int, window_s: float, retry_after: int) -> Problem:
    return Problem(
        429,
        "Too many requests",
        f"owner {owner!r} may submit {limit} times per {window_s:g} s (SLEDYNE_SUBMIT_RATE); retry in {retry_after} s",
        kind="rate-limited",
        headers={"Retry-After": str(retry_after)},
        limit="SLEDYNE_SUBMIT_RATE",
        rate=limit,
        window_s=window_s,
        retry_after_s=retry_after,
    )


# --- the quota ---------------------------------------------------------------------------------------


def pending_rides(archive: Archive, study: StudyRecord) -> int:
    """The study's rides not yet ridden (its succeeded chunks' realizations subtracted)."""
    state = archive.study_state(study.id, (), study=study)
    return max(0, total_rides(study) - state.done)


def _ridden_of_live_studies(owner: str | None):
    """Per live study of the owner, the realizations its succeeded chunks have ridden (the ``done`` of
    a status poll): one grouped query for them all."""
    from sqlalchemy import func, select

    from archive.fairness import LIVE_STUDY
    from archive.records import RunStatus
    from archive.tables import Run, Study, StudyRunLink

    who = Study.owner.is_(None) if owner is None else Study.owner == owner
    return (
        select(StudyRunLink.study_id, func.sum(Run.summary["realizations"].as_integer()))
        .join(Run, Run.id == StudyRunLink.run_id)
        .join(Study, Study.id == StudyRunLink.study_id)
        .where(who, Study.status.in_(LIVE_STUDY), Run.status == RunStatus.SUCCEEDED.value)
        .group_by(StudyRunLink.study_id)
    )


def owner_usage(archive: Archive, owner: str) -> int:
    """The rides the owner has queued or running: those not yet ridden of its live studies. Two
    queries whatever their number (a poll's read per study made a submission's cost grow with the
    owner's queue: 50 live studies were 150 queries)."""
    studies = archive.live_studies_of(owner)
    if not studies:
        return 0
    with archive.engine.connect() as c:
        ridden = {study_id: int(n or 0) for study_id, n in c.execute(_ridden_of_live_studies(owner))}
    return sum(max(0, total_rides(study) - ridden.get(study.id, 0)) for study in studies)


def check_ride_quota(archive: Archive, settings: ApiSettings, owner: str, requested: int) -> None:
    """Refuse adding ``requested`` rides to the owner's queued and running work beyond its quota."""
    quota = settings.ride_quota
    if quota <= 0:
        return
    if requested > quota:
        raise invalid_field(
            "realizations",
            f"the study has {requested} rides (cases × realizations), more than the quota of {quota} rides "
            "an owner may have queued or running (SLEDYNE_RIDE_QUOTA)",
            title="Study larger than the quota",
        )
    usage = owner_usage(archive, owner)
    if usage + requested > quota:
        raise Problem(
            429,
            "Quota exceeded",
            f"owner {owner!r} has {usage} rides queued or running; {requested} more would pass the quota of "
            f"{quota} (SLEDYNE_RIDE_QUOTA); retry once some of them are done, or cancel a study",
            kind="quota-exceeded",
            headers={"Retry-After": str(QUOTA_RETRY_AFTER_S)},
            quota="SLEDYNE_RIDE_QUOTA",
            limit=quota,
            usage=usage,
            requested=requested,
            unit="rides",
        )
