"""A durable queue of reports (sqlite3): a robot process that dies and restarts loses none.

Every outcome is written to the queue, and committed, before it is sent; it leaves the queue once
the daemon acknowledged it. A process that restarts on the same file sends what is left first,
in order and with the same report ids, so the daemon counts each outcome exactly once whether its
earlier send got through or not.

What the daemon refuses is told apart by why:
  - for the outcome's content (400, 409, 413: it never will take this one): the outcome moves to
    the ``refused`` table, with the reason, rather than block the queue for ever (``refused()``);
  - for the credentials (401: no or unknown token; 403: the token's role may not write this
    robot): the outcome is fine, the token is not. Everything stays queued, in order, and is
    resent by the first flush after the token is fixed; each such refusal is logged as an error
    with the fix (logger "a3p"), counted (``credential_refusals_total()``) and kept
    (``credentials_problem()``);
  - for the daemon's state (408, 429, 5xx) or no answer: everything stays queued for later.

Thread safety: one ReportQueue per thread (sqlite3 connections are not shared).
"""
from __future__ import annotations

import json
import logging
import sqlite3
import time
from typing import Any, Dict, List, Optional, Tuple

# A row of the pending table: (seq, robot, task, outcome JSON).
Row = Tuple[Any, ...]

from .client import Client, ProblemError, Unreachable
from .types import Outcome

__all__ = ["ReportQueue"]

_log = logging.getLogger("a3p")

# Refusals that are about the request's credentials, not its content: the outcomes stay queued.
_CREDENTIALS = (401, 403)
# Refusals that say "not now" (a deadline, a connection cap): the outcomes stay queued.
_TRANSIENT = (408, 429)

_SCHEMA = """
CREATE TABLE IF NOT EXISTS pending(
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  robot TEXT NOT NULL, task TEXT NOT NULL, outcome TEXT NOT NULL, queued_at REAL NOT NULL);
CREATE TABLE IF NOT EXISTS refused(
  seq INTEGER PRIMARY KEY,
  robot TEXT NOT NULL, task TEXT NOT NULL, outcome TEXT NOT NULL, reason TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value INTEGER NOT NULL);
"""


class ReportQueue:
    """Outcomes waiting for the daemon, in a SQLite file (``":memory:"``: not durable)."""

    def __init__(self, path: str = ":memory:", batch: int = 500) -> None:
        self.path = path
        self.batch = batch
        self._db = sqlite3.connect(path, isolation_level=None)  # autocommit; explicit BEGINs
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=FULL")  # a queued report survives power loss too
        self._db.executescript(_SCHEMA)
        self._credentials: Optional[ProblemError] = None

    def close(self) -> None:
        self._db.close()

    def put(self, robot: str, task: str, outcome: Outcome) -> None:
        """Queues one outcome (durable when this returns). REQUIRES: it has a report_id.

        It also records, in the same transaction, whether its episode is left open with a
        learning step waiting for its successor (see ``abandon_open_episode``)."""
        if "report_id" not in outcome:
            raise ValueError("a queued outcome needs a report_id (resends must be recognised)")
        with self._db:  # the outcome and the counts, together
            self._db.execute("BEGIN")
            self._db.execute("INSERT INTO pending(robot, task, outcome, queued_at) VALUES(?,?,?,?)",
                             (robot, task, json.dumps(outcome), time.time()))
            self._bump("queued")
            if "episode" in outcome:
                waiting = not outcome.get("end", False) and ("approach" in outcome or self._get("open") == 1)
                self._set("open", 1 if waiting else 0)

    def abandon_open_episode(self) -> bool:
        """Called by a process that starts on this file: an episode the last process left open
        ends here. Its last learning step stays in the daemon's log but is never learned (its
        next state never happened; a3pd releases a step when its successor arrives). True when
        there was one; counted in ``abandoned_total``."""
        with self._db:
            self._db.execute("BEGIN")
            if self._get("open") != 1:
                return False
            self._set("open", 0)
            self._bump("abandoned")
            return True

    def abandoned_total(self) -> int:
        """Episodes abandoned by a process that died in them."""
        return self._get("abandoned")

    def _get(self, key: str) -> int:
        row = self._db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return int(row[0]) if row else 0

    def _set(self, key: str, value: int) -> None:
        self._db.execute("INSERT INTO meta(key, value) VALUES(?, ?) "
                         "ON CONFLICT(key) DO UPDATE SET value = excluded.value", (key, value))

    def queued_total(self) -> int:
        """Outcomes ever queued in this file (delivered or not)."""
        return self._get("queued")

    def _bump(self, key: str) -> int:
        self._db.execute("INSERT INTO meta(key, value) VALUES(?, 1) "
                         "ON CONFLICT(key) DO UPDATE SET value = value + 1", (key,))
        return int(self._db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()[0])

    def __len__(self) -> int:
        return int(self._db.execute("SELECT count(*) FROM pending").fetchone()[0])

    def counter(self, key: str) -> int:
        """Increments and returns a persistent counter (episode numbers survive restarts)."""
        with self._db:
            self._db.execute("BEGIN")
            return self._bump(key)

    def credentials_problem(self) -> Optional[ProblemError]:
        """The last refusal for credentials (401/403) since the queue last delivered; None once
        the token works again."""
        return self._credentials

    def credential_refusals_total(self) -> int:
        """Flushes stopped by a refusal of the credentials (the outcomes stayed queued)."""
        return self._get("credential_refusals")

    def refused(self) -> List[Tuple[str, str, Outcome, str]]:
        """(robot, task, outcome, reason) of every outcome the daemon refused for its content."""
        rows = self._db.execute("SELECT robot, task, outcome, reason FROM refused ORDER BY seq")
        return [(r, t, json.loads(o), why) for r, t, o, why in rows]

    def flush(self, client: Client) -> bool:
        """Sends what is queued, oldest first, a batch per (robot, task) run; True when the queue
        is empty. Stops at the first unreachable daemon (the rest waits for the next flush)."""
        while True:
            rows = self._db.execute(
                "SELECT seq, robot, task, outcome FROM pending ORDER BY seq LIMIT ?", (self.batch,)).fetchall()
            if not rows:
                return True
            # The first run of one task: a batch is one request.
            robot, task = rows[0][1], rows[0][2]
            end = next((i for i, r in enumerate(rows) if (r[1], r[2]) != (robot, task)), len(rows))
            run = rows[:end]
            outcomes = [json.loads(r[3]) for r in run]
            try:
                client.report(robot, task, outcomes, retry=False)  # the queue is the retry
            except Unreachable:
                return False
            except ProblemError as e:
                if e.status in _CREDENTIALS:
                    self._credentials_refused(robot, e)
                    return False
                if e.status >= 500 or e.status in _TRANSIENT:
                    return False  # the daemon's trouble: try again later
                if len(run) > 1:
                    # Find the outcome it refuses: one at a time from here.
                    if not self._send_one_by_one(client, run):
                        return False
                    continue
                self._refuse(run[0], e)
                continue
            self._credentials = None
            self._forget([r[0] for r in run])

    def _send_one_by_one(self, client: Client, run: List[Row]) -> bool:
        for row in run:
            try:
                client.report(row[1], row[2], [json.loads(row[3])], retry=False)
            except Unreachable:
                return False
            except ProblemError as e:
                if e.status in _CREDENTIALS:
                    self._credentials_refused(row[1], e)
                    return False
                if e.status >= 500 or e.status in _TRANSIENT:
                    return False
                self._refuse(row, e)
                continue
            self._credentials = None
            self._forget([row[0]])
        return True

    def _credentials_refused(self, robot: str, e: ProblemError) -> None:
        first = self._credentials is None
        self._credentials = e
        with self._db:
            self._db.execute("BEGIN")
            n = self._bump("credential_refusals")
        if first or n % 100 == 0:  # loud, but not once per step of a robot that runs on
            fix = ("no token, or one the daemon does not know: give the robot a token "
                   "(A3P_TOKEN, or Client(token=...); docs/ops.md, \"Securing a3pd\")"
                   if e.status == 401 else
                   f"the token's role may not write robot {robot}: it needs a robot:{robot} "
                   "(or admin) token")
            _log.error("a3pd refused the queued reports for their credentials (%s): %s. "
                       "The %d outcomes stay queued and are sent once the token works "
                       "(refusal %d)", e, fix, len(self), n)

    def _refuse(self, row: Row, e: ProblemError) -> None:
        with self._db:
            self._db.execute("BEGIN")
            self._db.execute("INSERT INTO refused(seq, robot, task, outcome, reason) VALUES(?,?,?,?,?)",
                             (row[0], row[1], row[2], row[3], str(e)))
            self._db.execute("DELETE FROM pending WHERE seq = ?", (row[0],))

    def _forget(self, seqs: List[int]) -> None:
        with self._db:
            self._db.execute("BEGIN")
            self._db.executemany("DELETE FROM pending WHERE seq = ?", [(s,) for s in seqs])

    def pending(self) -> List[Dict[str, object]]:
        """The queued outcomes, oldest first (for inspection)."""
        rows = self._db.execute("SELECT robot, task, outcome FROM pending ORDER BY seq")
        return [{"robot": r, "task": t, "outcome": json.loads(o)} for r, t, o in rows]

