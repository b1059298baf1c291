"""The v1 HTTP API of a3pd as typed calls (docs/api.md), on the standard library only.

Answers are the daemon's JSON as dicts (their shapes are the TypedDicts of a3p.types, written
from schemas/*.json and checked against them by tests/test_types.py). Errors are exceptions: ``Unreachable`` when no answer
came (its message names the URL), ``ProblemError`` carrying the daemon's problem+json otherwise.

Retries: a transport failure or a 503 (shedding, stopping) is retried with backoff only where a
retry cannot count anything twice: reads, deletes, definitions, and reports whose every outcome
has a report id (``report`` gives them one when the caller did not).
"""
from __future__ import annotations

import json
import os
import ssl
import time
import urllib.error
import urllib.parse
import urllib.request
import uuid
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Union, cast

from .types import (
    Backup,
    Decision,
    ExploreAnswer,
    History,
    ImportResult,
    IngestResult,
    Outcome,
    Policy,
    RiskCurve,
    Robots,
    Summary,
    Table,
    Task,
    TaskDefinition,
    TaskList,
    Token,
    TokenList,
)

__all__ = ["Client", "A3PError", "ProblemError", "Unreachable"]


class A3PError(Exception):
    """Anything that went wrong talking to a3pd."""


class Unreachable(A3PError):
    """No answer: the daemon is down, the network is, or TLS failed."""

    def __init__(self, url: str, reason: str) -> None:
        super().__init__(f"cannot reach {url}: {reason}")
        self.url = url
        self.reason = reason


class ProblemError(A3PError):
    """The daemon answered with a problem (RFC 9457): ``problem`` is its body as a dict."""

    def __init__(self, status: int, problem: Dict[str, Any]) -> None:
        self.status = status
        self.problem = problem
        self.code: str = problem.get("code", "")
        self.detail: str = problem.get("detail", f"HTTP {status}")
        self.errors: List[Dict[str, str]] = problem.get("errors", [])
        super().__init__(f"{status} {self.code}: {self.detail}")


def _bool(v: bool) -> str:
    return "true" if v else "false"


def _problem(e: urllib.error.HTTPError) -> "ProblemError":
    data = e.read()
    try:
        problem = json.loads(data)
    except ValueError:
        problem = {"detail": data.decode("utf-8", "replace") or e.reason}
    return ProblemError(e.code, problem)


def default_server() -> str:
    """Where the daemon is when no ``server`` is given, as the a3p CLI finds it: $A3P_SERVER;
    else the URL a3pd wrote to its --address-file ($A3P_ADDRESS_FILE, set in the container
    image); else http://$A3P_LISTEN (0.0.0.0 and :: asked on loopback); else loopback:7433."""
    if os.environ.get("A3P_SERVER"):
        return os.environ["A3P_SERVER"]
    address_file = os.environ.get("A3P_ADDRESS_FILE")
    if address_file:
        try:
            with open(address_file, encoding="utf-8") as f:
                url = f.readline().strip()
            if url:
                return url
        except OSError:
            pass
    listen = os.environ.get("A3P_LISTEN")
    if listen and ":" in listen:
        host, port = listen.rsplit(":", 1)
        host = {"0.0.0.0": "127.0.0.1", "::": "[::1]", "[::]": "[::1]"}.get(host, host)
        return f"http://{host}:{port}"
    return "http://127.0.0.1:7433"


def _remove(path: str) -> None:
    try:
        os.remove(path)
    except OSError:
        pass


class Client:
    """One daemon. Thread-safe (each call opens its own connection)."""

    def __init__(
        self,
        server: Optional[str] = None,
        token: Optional[str] = None,
        ca_file: Optional[str] = None,
        timeout: float = 10.0,
        retries: int = 3,
        backoff: float = 0.05,
    ) -> None:
        """``server`` defaults to ``default_server()`` ($A3P_SERVER, $A3P_ADDRESS_FILE,
        $A3P_LISTEN, loopback:7433); ``token`` to $A3P_TOKEN."""
        self.server = (server or default_server()).rstrip("/")
        self.token = token if token is not None else os.environ.get("A3P_TOKEN")
        self.timeout = timeout
        self.retries = retries
        self.backoff = backoff
        self._ssl: Optional[ssl.SSLContext] = None
        if self.server.startswith("https://"):
            self._ssl = ssl.create_default_context(cafile=ca_file or os.environ.get("A3P_CA_FILE"))

    # -- transport ------------------------------------------------------------------------------

    def request(
        self,
        method: str,
        path: str,
        body: Optional[Union[bytes, Iterable[bytes]]] = None,
        content_type: str = "application/json",
        params: Optional[Mapping[str, Any]] = None,
        retry: bool = False,
        timeout: Optional[float] = None,
    ) -> Any:
        """Sends one request; the answer's JSON (None for 204). Raises Unreachable or ProblemError."""
        url = self.server + path
        if params:
            query = {k: (_bool(v) if isinstance(v, bool) else v) for k, v in params.items() if v is not None}
            if query:
                url += "?" + urllib.parse.urlencode(query)
        headers = {"Accept": "application/json"}
        if body is not None:
            headers["Content-Type"] = content_type  # urllib's default would be refused (415)
        if self.token:
            headers["Authorization"] = "Bearer " + self.token
        delay = self.backoff
        for attempt in range(self.retries + 1 if retry else 1):
            if attempt:
                time.sleep(delay)
                delay *= 2
            req = urllib.request.Request(url, data=body, method=method, headers=headers)
            try:
                with urllib.request.urlopen(req, timeout=timeout or self.timeout, context=self._ssl) as r:
                    data = r.read()
                    return json.loads(data) if data else None
            except urllib.error.HTTPError as e:
                if e.code == 503 and retry and attempt < self.retries:
                    continue  # shedding or stopping: worth another try
                raise _problem(e) from None
            except (urllib.error.URLError, OSError) as e:
                reason = getattr(e, "reason", e)
                if attempt >= (self.retries if retry else 0):
                    raise Unreachable(self.server, str(reason)) from None
        raise AssertionError("not reached")

    def _task(self, robot: str, task: str, tail: str = "") -> str:
        q = urllib.parse.quote
        return f"/v1/robots/{q(robot, safe='')}/tasks/{q(task, safe='')}{tail}"

    # -- reporting ------------------------------------------------------------------------------

    def report(self, robot: str, task: str, outcomes: Sequence[Outcome], retry: bool = True) -> IngestResult:
        """Reports outcomes (one batch, committed together). An outcome without a report_id gets
        one, so that the report can be retried without counting anything twice. ``retry=False``:
        one attempt (a ReportQueue is its own retry)."""
        batch = [dict(o) for o in outcomes]
        for o in batch:
            o.setdefault("report_id", uuid.uuid4().hex)
        body = json.dumps({"outcomes": batch}).encode()
        return cast(IngestResult, self.request("POST", self._task(robot, task, "/outcomes"), body, retry=retry))

    def report_episode(self, robot: str, task: str, episode: str, steps: Sequence[Outcome]) -> IngestResult:
        """A whole episode, steps in order (their report ids default to ``episode:index``)."""
        body = json.dumps({"episode": episode, "steps": [dict(s) for s in steps]}).encode()
        return cast(IngestResult, self.request("POST", self._task(robot, task, "/episodes"), body, retry=True))

    def import_file(
        self,
        file: Union[str, "os.PathLike[str]", Any],
        content_type: Optional[str] = None,
        mode: str = "strict",
    ) -> ImportResult:
        """Streams a CSV or NDJSON file (a path, or a binary file object) to /v1/import. The type
        defaults from the extension (.csv; .ndjson, .jsonl, .json) or the first byte."""
        f = open(file, "rb") if isinstance(file, (str, os.PathLike)) else file
        try:
            head = f.read(4096)
            if content_type is None:
                name = str(file) if isinstance(file, (str, os.PathLike)) else getattr(f, "name", "")
                if str(name).endswith(".csv"):
                    content_type = "text/csv"
                elif str(name).endswith((".ndjson", ".jsonl", ".json")):
                    content_type = "application/x-ndjson"
                else:
                    first = head.lstrip(b"\xef\xbb\xbf").lstrip()[:1]
                    content_type = "application/x-ndjson" if first == b"{" else "text/csv"

            def chunks() -> Iterable[bytes]:
                yield head
                while True:
                    block = f.read(1 << 16)
                    if not block:
                        return
                    yield block

            # Not retried: a stream cannot be sent twice (and the import is all or nothing anyway).
            return cast(ImportResult, self.request("POST", "/v1/import", chunks(), content_type,
                                                   params={"mode": mode}, timeout=3600))
        finally:
            if f is not file:
                f.close()

    # -- deciding -------------------------------------------------------------------------------

    def decision(self, robot: str, task: str, state: str, risk: float,
                 deadline: Optional[float] = None, explore: bool = False, retry: bool = True) -> Decision:
        """The approach to take in ``state`` at risk level ``risk`` (0: avoid outliers, 1: fastest
        on average), with its figures and 95 % intervals; ``untried`` when exploration chose an
        approach nobody has tried (then no figures)."""
        return cast(Decision, self.request("GET", self._task(robot, task, "/decision"), retry=retry,
                                           params={"state": state, "risk": risk, "deadline": deadline,
                                                   "explore": explore}))

    def explore(self, robot: str, task: str, state: str, approaches: Optional[Sequence[str]] = None,
                risk: Optional[float] = None, uniforms: Optional[Sequence[float]] = None,
                retry: bool = True) -> ExploreAnswer:
        """What a learning robot should run: the greedy approach (least Q, or the policy's at
        ``risk``) with the exploration rule applied."""
        params: Dict[str, Any] = {"state": state}
        if approaches:
            params["approaches"] = ",".join(approaches)
        if risk is not None:
            params.update(greedy="risk", risk=risk)
        if uniforms is not None:
            params.update(u1=repr(float(uniforms[0])), u2=repr(float(uniforms[1])))
        return cast(ExploreAnswer, self.request("GET", self._task(robot, task, "/explore"), params=params,
                                                retry=retry))

    def policy(self, robot: str, task: str, risk: float, deadline: Optional[float] = None) -> Policy:
        return cast(Policy, self.request("GET", self._task(robot, task, "/policy"), retry=True,
                                         params={"risk": risk, "deadline": deadline}))

    def risk_curve(self, robot: str, task: str, steps: int = 21, deadline: Optional[float] = None) -> RiskCurve:
        return cast(RiskCurve, self.request("GET", self._task(robot, task, "/risk-curve"), retry=True,
                                            params={"steps": steps, "deadline": deadline}))

    # -- looking --------------------------------------------------------------------------------

    def table(self, robot: str, task: str) -> Table:
        return cast(Table, self.request("GET", self._task(robot, task, "/table"), retry=True))

    def history(self, robot: str, task: str) -> History:
        return cast(History, self.request("GET", self._task(robot, task, "/history"), retry=True))

    def task(self, robot: str, task: str) -> Task:
        return cast(Task, self.request("GET", self._task(robot, task), retry=True))

    def put_task(self, robot: str, task: str, definition: TaskDefinition) -> Task:
        body = json.dumps(definition).encode()
        return cast(Task, self.request("PUT", self._task(robot, task), body, retry=True))

    def delete_task(self, robot: str, task: str) -> None:
        self.request("DELETE", self._task(robot, task), retry=True)

    def tasks(self, robot: str) -> List[Dict[str, Any]]:
        """Every task of ``robot`` (all pages)."""
        return self._all(f"/v1/robots/{urllib.parse.quote(robot, safe='')}/tasks", "tasks")

    def robots(self) -> List[Dict[str, Any]]:
        """Every robot (all pages)."""
        return self._all("/v1/robots", "robots")

    def summary(self, limit: Optional[int] = None, cursor: Optional[str] = None) -> Summary:
        """One page of the fleet summary (``next_cursor`` is in the answer when there are more)."""
        return cast(Summary, self.request("GET", "/v1/summary", params={"limit": limit, "cursor": cursor}, retry=True))

    def _all(self, path: str, key: str) -> List[Dict[str, Any]]:
        rows: List[Dict[str, Any]] = []
        cursor: Optional[str] = None
        while True:
            page = self.request("GET", path, params={"cursor": cursor}, retry=True)
            rows.extend(page.get(key, []))
            cursor = page.get("next_cursor")
            if not cursor:
                return rows

    def ready(self) -> bool:
        """True when the daemon answers /readyz with 200."""
        try:
            self.request("GET", "/readyz")
            return True
        except A3PError:
            return False

    # -- tokens (admin) -------------------------------------------------------------------------

    def create_token(self, role: str, name: str = "") -> Token:
        """Makes a token; its secret (``token``) is in this answer only. Not retried: a retry
        after a lost answer would make a second token."""
        body = json.dumps({"role": role, "name": name} if name else {"role": role}).encode()
        return cast(Token, self.request("POST", "/v1/tokens", body))

    def tokens(self) -> TokenList:
        return cast(TokenList, self.request("GET", "/v1/tokens", retry=True))

    def revoke_token(self, token_id: str) -> None:
        self.request("DELETE", f"/v1/tokens/{urllib.parse.quote(token_id, safe='')}", retry=True)

    # -- operations (admin) ---------------------------------------------------------------------

    def backup(self, out: Union[str, "os.PathLike[str]"]) -> Backup:
        """Writes a consistent copy of the daemon's whole database to ``out`` (which must not
        exist: FileExistsError), through ``out.part``, checked against the size the daemon
        announced, fsynced, then renamed. Not retried: a retry would copy it all again."""
        path = os.fspath(out)
        if os.path.exists(path):
            raise FileExistsError(path)
        part = path + ".part"
        headers = {"Authorization": "Bearer " + self.token} if self.token else {}
        req = urllib.request.Request(self.server + "/v1/backup", headers=headers)
        got = 0
        try:
            with urllib.request.urlopen(req, timeout=3600, context=self._ssl) as r, open(part, "wb") as f:
                while True:
                    block = r.read(1 << 16)
                    if not block:
                        break
                    f.write(block)
                    got += len(block)
                f.flush()
                os.fsync(f.fileno())
                announced = {k: int(r.headers.get("A3p-Backup-" + k.replace("_", "-").title(), "-1"))
                             for k in ("bytes", "steps", "last_log_id")}
        except urllib.error.HTTPError as e:
            _remove(part)
            raise _problem(e) from None
        except (urllib.error.URLError, OSError) as e:
            _remove(part)
            raise Unreachable(self.server, str(getattr(e, "reason", e))) from None
        if got != announced["bytes"]:
            _remove(part)
            raise A3PError(f"the backup was cut short: {got} of {announced['bytes']} bytes")
        os.replace(part, path)
        return Backup(file=path, bytes=got, steps=announced["steps"],
                      last_log_id=announced["last_log_id"])


