"""Errors: every failed call raises an :class:`ApiError` carrying the API's code and message."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Type


@dataclass
class PhraseProblem:
    """What failed in a phrase (the "phrase" member of a query's or goal's error).

    For a word not understood (400): the ``word`` as read (lower case), its ``position``
    (0-based word index), its ``offset`` (characters into the phrase) and the closest known
    words, closest first (``suggestions``). For a phrase that denotes nothing (404): the part of
    the parse that found nothing (``failed_part``, e.g. "on a dining table").
    """

    word: str = ""
    position: int = 0
    offset: int = 0
    suggestions: List[str] = field(default_factory=list)
    failed_part: str = ""

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "PhraseProblem":
        return cls(str(j.get("word", "")), int(j.get("position", 0)), int(j.get("offset", 0)),
                   [str(w) for w in j.get("suggestions", [])], str(j.get("failed_part", "")))


class ApiError(Exception):
    """A call the server refused or that could not be made.

    ``status``: the HTTP status (0 when no answer came); ``code``: the API's error code
    (invalid_argument, out_of_range, unauthorized, not_found, conflict, too_large,
    unprocessable, unsupported, unavailable, io_error, internal, http_error) or, without an
    answer, "unreachable"; ``message``: the server's message or what went wrong on the way;
    ``retry_after``: the seconds a 503 asked to wait, if it said; ``phrase``: for a phrase
    the server could not read or that denotes nothing, what failed (a :class:`PhraseProblem`),
    else None; ``details``: the answer's whole "error" object (empty without one).
    """

    def __init__(self, status: int, code: str, message: str,
                 retry_after: Optional[float] = None,
                 details: Optional[Dict[str, Any]] = None) -> None:
        super().__init__("%s (HTTP %d): %s" % (code, status, message) if status
                         else "%s: %s" % (code, message))
        self.status = status
        self.code = code
        self.message = message
        self.retry_after = retry_after
        self.details: Dict[str, Any] = dict(details or {})
        phrase = self.details.get("phrase")
        self.phrase: Optional[PhraseProblem] = (PhraseProblem.from_json(phrase)
                                                if isinstance(phrase, dict) else None)


class TransportError(ApiError):
    """The server could not be reached, or the connection broke before an answer came."""

    def __init__(self, message: str) -> None:
        super().__init__(0, "unreachable", message)


class InvalidArgument(ApiError):
    """400: malformed input (invalid_argument or out_of_range); nothing changed."""


class Unauthorized(ApiError):
    """401: a missing or wrong bearer token."""


class NotFound(ApiError):
    """404: no such session, object, frame or answer."""


class Conflict(ApiError):
    """409: the session name is taken, the frame's stamp is already in the session, or the
    session keeps no raw frames to replay."""


class TooLarge(ApiError):
    """413: the body, an image or a list is beyond the server's limit."""


class Unsupported(ApiError):
    """415: a media type (or an OctoMap tree type) the server does not read."""


class Unavailable(ApiError):
    """503: the frame queue is full or the server is stopping; retry after ``retry_after``."""


class ServerError(ApiError):
    """5xx other than 503: the store failed (io_error) or the server did (internal)."""


_BY_STATUS: Dict[int, Type[ApiError]] = {400: InvalidArgument, 401: Unauthorized,
                                         404: NotFound, 409: Conflict, 413: TooLarge,
                                         415: Unsupported, 503: Unavailable}


def error_for(status: int, code: str, message: str, retry_after: Optional[float] = None,
              details: Optional[Dict[str, Any]] = None) -> ApiError:
    """The exception of an error answer (``details``: its "error" object)."""
    cls = _BY_STATUS.get(status, ServerError if status >= 500 else ApiError)
    return cls(status, code, message, retry_after, details)
