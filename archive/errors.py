"""What the archive refuses, as exceptions its callers can tell apart (the API maps them to 404 and 409)."""

from __future__ import annotations


class ArchiveError(RuntimeError):
    """Something the archive refuses to do."""


class NotFoundError(ArchiveError, LookupError):
    """No model, study, run or artifact with that id or content hash."""


class RunConflictError(ArchiveError):
    """A succeeded run was completed again with a different summary or arrays."""


class ModelInUseError(ArchiveError):
    """A model that runs of a study still name cannot be deleted (their re-rides need it)."""


class StudyLiveError(ArchiveError):
    """A queued or running study cannot be deleted (cancel it first)."""
