"""The shapes of a3pd's bodies as TypedDicts (from schemas/*.json; docs/api.md explains each
field). For type checkers and editors: at run time they are plain dicts. tests/test_types.py
checks each against the daemon's own schemas, field by field."""
from __future__ import annotations

from typing import Dict, List, Optional, TypedDict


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


class Regime(TypedDict, total=False):
    n: int
    mean: float
    sd: float


class Drift(TypedDict, total=False):
    """A change of a pair's durations (docs/learning.md)."""

    at: int  # the pair's duration count when found
    direction: str  # slower or faster
    adapted: bool
    before: Regime
    after: Regime


class Event(TypedDict, total=False):
    kind: str
    state: str
    approach: str
    mean: float
    entries: int
    drift: Drift
    at: str
    log_id: int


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
    effective_n: Optional[float]
    expected_time: Optional[List[float]]  # None: a state has one duration (see unknown)
    var: Optional[List[float]]
    cvar: Optional[List[float]]
    outlier_probability: List[float]
    unknown: str


class Figures(TypedDict, total=False):
    expected_time: float
    cvar: float
    var: float
    outlier_probability: float
    deadline_probability: float
    unaccounted_probability: float
    mixture: List[Component]
    intervals: Intervals
    extrapolated: bool  # the tail figures are the model's beyond what was seen
    largest_observed: float


class Alternative(Figures, total=False):
    approach: str
    policy: Dict[str, str]


class OutlierMode(TypedDict, total=False):
    mean: float
    sd: float
    probability: float


class Decision(Figures, total=False):
    state: str
    risk: float
    deadline: float
    approach: str
    explored: bool
    why: str  # when explored: untried, under-sampled or epsilon
    settled: List[str]  # with explore: clearly worse at r, explored by epsilon only
    untried: bool  # then no figures: nobody has an outcome of this approach
    method: str
    policy: Dict[str, str]
    outliers: List[OutlierMode]
    alternatives: List[Alternative]


class ExploreAnswer(TypedDict, total=False):
    state: str
    approach: str
    explored: bool
    why: str  # when explored: untried, under-sampled or epsilon
    greedy: str
    rule: str
    urgency: Dict[str, float]
    settled: List[str]  # rule=risk: clearly worse at r (95 % intervals apart): urgency 0


class Policy(Figures, total=False):
    risk: float
    start: str
    policy: Dict[str, str]
    method: str


class RiskPoint(Figures, total=False):
    risk: float
    policy: Dict[str, str]


# "from" is a keyword: the functional form.
SwitchPoint = TypedDict("SwitchPoint", {"risk": float, "from": Dict[str, str], "to": Dict[str, str]},
                        total=False)


class RiskCurve(TypedDict, total=False):
    start: str
    points: List[RiskPoint]
    switch_points: List[SwitchPoint]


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
    next_states: Dict[str, float]  # "$end" for the end of the task
    resolution: float  # the logging step in use
    last_change: Drift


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


class HistoryMode(TypedDict, total=False):
    mean: float
    sd: float
    probability: float
    outlier: bool


class HistoryPair(TypedDict, total=False):
    state: str
    approach: str
    n: int
    q: float
    modes: List[HistoryMode]


class HistoryPolicy(TypedDict, total=False):
    risk: float
    expected_time: float
    cvar: float
    policy: Dict[str, str]


class HistoryPoint(TypedDict, total=False):
    at: str  # when its outcome happened (the step's at, else its arrival)
    received_at: str  # when the daemon took it
    log_id: int
    outcomes: int
    entries: int
    pairs: List[HistoryPair]
    policies: List[HistoryPolicy]  # empty when not searched (yet, or past its budget)


class HistoryEvent(Event, total=False):
    """A table event, or a new definition (kind "definition": at, log_id, entries only)."""


class RecentDurations(TypedDict, total=False):
    state: str
    approach: str
    durations: List[float]


class History(TypedDict, total=False):
    robot: str
    task: str
    profile: str
    outcomes: int
    entries: int
    stride: int  # outcomes between two points
    policies_pending: int  # points whose policies are still being searched (in the background)
    points: List[HistoryPoint]
    events: List[HistoryEvent]
    recent: List[RecentDurations]
    next_cursor: str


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
    definition: Optional[TaskDefinition]  # None: none stored


class TaskSummary(TypedDict, total=False):
    robot: str
    task: str
    profile: str
    outcomes: int
    entries: int
    states: int
    created_at: str
    last_at: str
    drift_events: int


class ClusterMissing(TypedDict, total=False):
    node: str
    url: str
    why: str


class ClusterReport(TypedDict, total=False):
    """On a node of a cluster: who answered a fleet-wide read (docs/api.md)."""

    node: str
    nodes: int
    answered: int
    missing: List[ClusterMissing]
    unloaded: int
    membership_age_s: Optional[float]  # None: the node has not read who holds what yet


class TaskList(TypedDict, total=False):
    robot: str
    tasks: List[TaskSummary]
    next_cursor: str
    cluster: ClusterReport


class RobotRow(TypedDict, total=False):
    robot: str
    tasks: int
    outcomes: int


class Robots(TypedDict, total=False):
    robots: List[RobotRow]
    next_cursor: str
    cluster: ClusterReport


class Summary(TypedDict, total=False):
    robots: int
    tasks: int
    outcomes: int
    entries: int
    task_list: List[TaskSummary]
    next_cursor: str
    cluster: ClusterReport


class FleetRow(TypedDict, total=False):
    """One robot with the task; start, approach, policy, figures and method when it has a policy."""

    robot: str
    outcomes: int
    entries: int
    states: int
    last_at: str
    drift_events: int
    start: str
    approach: str
    policy: Dict[str, str]
    figures: Figures
    method: str


class Fleet(TypedDict, total=False):
    task: str
    risk: float
    complete: bool  # False: the query budget ran out; later rows have no policy
    robots: List[FleetRow]
    next_cursor: str
    cluster: ClusterReport


class Rejected(TypedDict, total=False):
    line: int
    field: str
    reason: str


class ImportResult(TypedDict, total=False):
    mode: str
    rows: int
    accepted: int  # steps stored
    duplicates: int  # steps already known (their report id, or their row's key from the source)
    conflicts: int  # steps left out: their report id was logged before with another outcome
    rejected_count: int
    tasks: int
    episodes_refused: int  # episodes left out whole for a rejected row (mode=skip)
    episode_rows_refused: int
    unkeyed: int  # steps stored with no report id and no source: an import again counts them again
    ignored_columns: List[str]
    rejected: List[Rejected]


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
    """What ``Client.backup`` wrote: the file, its size, the steps in its log and the newest
    one's log id."""

    file: str
    bytes: int
    steps: int
    last_log_id: int
