"""The shapes of a3pd's bodies as TypedDicts (from schemas/*.json; docs/api.md explains each
field). For type checkers and editors: at run time they are plain dicts."""
from __future__ import annotations

from typing import Dict, List, TypedDict


class Outcome(TypedDict, total=False):
    """One outcome to report: ``state`` and ``duration`` (seconds) are needed."""

    state: str
    approach: str
    duration: float
    report_id: str
    episode: str
    next_state: str
    end: bool
    at: str


class Event(TypedDict, total=False):
    kind: str
    state: str
    approach: str
    mean: float
    entries: int


class IngestResult(TypedDict, total=False):
    accepted: int
    duplicates: int
    events: List[Event]


class Component(TypedDict, total=False):
    weight: float
    mean: float
    sd: float


class Intervals(TypedDict, total=False):
    level: float
    effective_n: float
    expected_time: List[float]
    cvar: List[float]
    outlier_probability: List[float]


class Figures(TypedDict, total=False):
    expected_time: float
    cvar: float
    var: float
    outlier_probability: float
    deadline_probability: float
    unaccounted_probability: float
    mixture: List[Component]
    intervals: Intervals


class Alternative(Figures, total=False):
    approach: str
    policy: Dict[str, str]


class Decision(Figures, total=False):
    state: str
    risk: float
    deadline: float
    approach: str
    explored: bool
    untried: bool  # then no figures: nobody has an outcome of this approach
    method: str
    policy: Dict[str, str]
    outliers: List[Dict[str, float]]
    alternatives: List[Alternative]


class ExploreAnswer(TypedDict, total=False):
    state: str
    approach: str
    explored: bool
    greedy: str
    rule: str
    urgency: Dict[str, float]


class Policy(Figures, total=False):
    risk: float
    start: str
    policy: Dict[str, str]
    method: str


class RiskPoint(Figures, total=False):
    risk: float
    policy: Dict[str, str]


class RiskCurve(TypedDict, total=False):
    points: List[RiskPoint]
    switch_points: List[Dict[str, object]]  # risk, from, to ("from" is a keyword: a dict here)


class Mode(TypedDict, total=False):
    mean: float
    sd: float
    probability: float
    n: int
    outlier: bool
    tentative: bool


class Pair(TypedDict, total=False):
    approach: str
    n: int
    q: float
    modes: List[Mode]
    next_states: Dict[str, float]


class TableState(TypedDict, total=False):
    state: str
    approaches: List[Pair]


class Table(TypedDict, total=False):
    robot: str
    task: str
    profile: str
    outcomes: int
    entries: int
    states: List[TableState]


class HistoryPoint(TypedDict, total=False):
    at: str
    outcomes: int
    entries: int


class History(TypedDict, total=False):
    robot: str
    task: str
    outcomes: int
    entries: int
    points: List[HistoryPoint]


class StateDefinition(TypedDict, total=False):
    state: str
    approaches: List[str]
    terminal: bool


class TaskDefinition(TypedDict, total=False):
    profile: str  # paper or robust
    start: str
    states: List[StateDefinition]
    resolution: float
    drift: str  # adapt, detect or off


class Task(TypedDict, total=False):
    robot: str
    task: str
    profile: str
    outcomes: int
    entries: int
    created_at: str
    definition: TaskDefinition


class TaskList(TypedDict, total=False):
    robot: str
    tasks: List[Dict[str, object]]
    next_cursor: str


class Robots(TypedDict, total=False):
    robots: List[Dict[str, object]]
    next_cursor: str


class Summary(TypedDict, total=False):
    robots: int
    tasks: int
    outcomes: int
    entries: int
    task_list: List[Dict[str, object]]
    next_cursor: str


class ImportResult(TypedDict, total=False):
    mode: str
    rows: int
    accepted: int
    duplicates: int
    rejected_count: int
    tasks: int
    rejected: List[Dict[str, object]]


class Token(TypedDict, total=False):
    id: str
    role: str
    name: str
    created_at: str
    revoked_at: str
    token: str  # the secret, in the answer that made it only


class TokenList(TypedDict, total=False):
    tokens: List[Token]


class Backup(TypedDict):
    """What ``Client.backup`` wrote: the file, its size, its outcomes and the newest one's log id."""

    file: str
    bytes: int
    outcomes: int
    last_log_id: int
