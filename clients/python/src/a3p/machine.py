"""A SMACH-style task state machine whose learning states ask a3pd which approach to take (the
paper's Fig. 2, StateMachineRL), like the C++ a3p::client::TaskMachine.

    machine = TaskMachine(Client(), "pr2", "corridor", queue="pr2-reports.db")
    machine.add(LearningState("NAV", {"auto": nav_auto, "tele": nav_tele}, {"done": "TASK"}))
    machine.add(PlainState("OPEN_DOOR", open_door, {"done": "TASK"}))
    machine.add(LearningState("TASK", {"auto": turn_knob}, {"done": None}))
    trace = machine.run(risk=0.1)           # acts: the policy's choice at r = 0.1
    trace = machine.run(risk=0.1, learn=True)  # learns: the exploration rule may try others

``run`` acts at its risk level unless asked to learn: a robot that should act at r pays for no
exploration it did not ask for (docs/learning.md, "Exploring").

An approach (or a plain state's action) is a callable returning its outcome label, or a
StepResult (label and, for simulations, the duration); the label picks the transition (None ends
the task). Each step is timed (time.monotonic) unless its result says how long it took, and
reported within its episode: the daemon adds a plain state's time to the learning state before it.

When the daemon cannot be reached the machine still runs: a learning state takes its default
approach (the first, unless ``default`` names another) and the reports wait in the queue (a
ReportQueue; durable when given a file), resent in order with the same report ids. A daemon that
refuses the machine's token (401/403) is no reason to stop the robot either: the default is
taken, the reports stay queued until the token works, and the refusal is logged as an error with
the fix (logger "a3p"); ``credentials_problem`` holds it. Each step is reported with ``at``, when
it started (UTC), so history shows when robots acted, not when a queue was flushed.
"""
from __future__ import annotations

import datetime
import logging
import time
import uuid
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Mapping, Optional, Tuple, Union

from .client import A3PError, Client, ProblemError
from .queue import ReportQueue
from .types import Outcome

__all__ = ["StepResult", "LearningState", "PlainState", "TaskMachine", "Step", "Trace"]

_log = logging.getLogger("a3p")


def _rfc3339(t: float) -> str:
    """A Unix time as RFC 3339 UTC with milliseconds, as the daemon writes times."""
    return datetime.datetime.fromtimestamp(t, datetime.timezone.utc).isoformat(
        timespec="milliseconds").replace("+00:00", "Z")

MIN_DURATION = 1e-6  # the daemon's floor (docs/api.md): a step measured as 0 s is sent as this


@dataclass
class StepResult:
    outcome: str = "done"
    duration: Optional[float] = None  # seconds; measured when None


Action = Callable[[], Union[str, StepResult, None]]


@dataclass
class LearningState:
    """A state with several approaches; the daemon's answer picks one."""

    name: str
    approaches: Mapping[str, Action]
    transitions: Mapping[str, Optional[str]]
    default: Optional[str] = None

    def __post_init__(self) -> None:
        if not self.approaches:
            raise ValueError(f"learning state {self.name} has no approach")
        if self.default is None:
            self.default = next(iter(self.approaches))
        elif self.default not in self.approaches:
            raise ValueError(f"default approach {self.default} is not one of {self.name}'s")


@dataclass
class PlainState:
    """A state with one way of doing it: timed and reported, nothing to learn."""

    name: str
    action: Action
    transitions: Mapping[str, Optional[str]]


@dataclass
class Step:
    state: str
    approach: Optional[str]
    outcome: str
    duration: float
    fallback: bool = False  # no answer to use (daemon away, token refused): the default was taken
    queued: bool = False  # its report still waits in the queue


@dataclass
class Trace:
    episode: str
    steps: List[Step] = field(default_factory=list)
    total: float = 0.0


class TaskMachine:
    def __init__(self, client: Client, robot: str, task: str,
                 queue: Union[ReportQueue, str, None] = None) -> None:
        """``queue``: a ReportQueue, a file for one (durable across restarts), or None (memory)."""
        self.client = client
        self.robot = robot
        self.task = task
        self.queue = queue if isinstance(queue, ReportQueue) else ReportQueue(queue or ":memory:")
        self.states: Dict[str, Union[LearningState, PlainState]] = {}
        self.start: Optional[str] = None
        # Episode ids are unique across processes and restarts: a run id, and a counter the
        # queue keeps.
        self._run = uuid.uuid4().hex[:12]
        self._credentials: Optional[ProblemError] = None
        # An episode the last process on this queue died in is over (see ReportQueue).
        self.queue.abandon_open_episode()

    def add(self, state: Union[LearningState, PlainState], start: bool = False) -> "TaskMachine":
        self.states[state.name] = state
        if start or self.start is None:
            self.start = state.name
        return self

    def check(self) -> None:
        """Raises ValueError when the machine is not well formed."""
        if self.start not in self.states:
            raise ValueError(f"the start state {self.start!r} is not defined")
        for s in self.states.values():
            for label, target in s.transitions.items():
                if target is not None and target not in self.states:
                    raise ValueError(f"state {s.name} leads to unknown state {target!r} on {label!r}")

    def choose(self, state: LearningState, risk: float, explore: bool, greedy_q: bool,
               uniforms: Optional[Callable[[], Tuple[float, float]]] = None) -> Tuple[str, bool]:
        """The approach to run in ``state`` and whether it is the fallback (daemon away)."""
        names = list(state.approaches)
        # One attempt: a robot whose daemon is away takes its default at once, not after retries.
        try:
            if explore:
                answer = self.client.explore(self.robot, self.task, state.name, names,
                                             risk=None if greedy_q else risk,
                                             uniforms=uniforms() if uniforms else None, retry=False)
                return answer["approach"], False
            return self.client.decision(self.robot, self.task, state.name, risk, retry=False)["approach"], False
        except ProblemError as e:
            if e.status == 404 or e.status == 409:
                return state.default or names[0], False  # nothing learned yet
            if e.status in (401, 403):
                self._credentials_refused(e)
            return state.default or names[0], True
        except A3PError:
            return state.default or names[0], True

    @property
    def credentials_problem(self) -> Optional[ProblemError]:
        """The daemon's last refusal of this machine's token (its questions or its queued
        reports), None once they get through again."""
        return self._credentials or self.queue.credentials_problem()

    def _credentials_refused(self, e: ProblemError) -> None:
        if self._credentials is None:  # once until it works again: loud, not once per step
            _log.error("a3pd refused this robot's token (%s): the machine takes its default "
                       "approaches and queues its reports until the token works; fix it with "
                       "A3P_TOKEN or Client(token=...): a robot:%s or admin token", e, self.robot)
        self._credentials = e

    def new_episode(self) -> str:
        """Sends what an earlier run (or process) left, then names a new episode."""
        self.queue.flush(self.client)
        return f"ep-{self._run}-{self.queue.counter('episodes')}"

    def step(self, state: Union[LearningState, PlainState], episode: str, index: int, risk: float,
             explore: bool = False, greedy_q: bool = False,
             uniforms: Optional[Callable[[], Tuple[float, float]]] = None,
             last: bool = False) -> Tuple[Step, Optional[str]]:
        """Runs step ``index`` of ``episode`` in ``state``: chooses the approach (a learning
        state), acts, times it, queues its report (durable) and sends it. Returns the step and the
        state it leads to (None: the end; ``last`` ends the episode anyway)."""
        approach: Optional[str] = None
        fallback = False
        if isinstance(state, LearningState):
            approach, fallback = self.choose(state, risk, explore, greedy_q, uniforms)
            if not fallback:
                self._credentials = None
            action = state.approaches.get(approach) or state.approaches[state.default or ""]
        else:
            action = state.action
        started = time.time()
        t0 = time.monotonic()
        result = action()
        elapsed = time.monotonic() - t0
        if not isinstance(result, StepResult):
            result = StepResult("done" if result is None else str(result))
        duration = result.duration if result.duration is not None else elapsed
        if result.outcome not in state.transitions:
            raise ValueError(f"state {state.name} has no transition for outcome {result.outcome!r}")
        target = state.transitions[result.outcome]
        outcome: Outcome = {"state": state.name, "duration": max(duration, MIN_DURATION),
                            "episode": episode, "report_id": f"{episode}-{index}",
                            "at": _rfc3339(started)}
        if approach is not None:
            outcome["approach"] = approach
        if target is None or last:
            outcome["end"] = True
        self.queue.put(self.robot, self.task, outcome)  # durable before it is sent
        delivered = self.queue.flush(self.client)
        return Step(state.name, approach, result.outcome, duration, fallback, not delivered), \
            (None if last else target)

    def run(self, risk: float = 0.0, learn: bool = False, greedy_q: bool = False,
            uniforms: Optional[Callable[[], Tuple[float, float]]] = None, max_steps: int = 1000,
            explore: Optional[bool] = None) -> Trace:
        """Runs one episode from the start state and reports each step. It acts at ``risk``
        (the policy's choice, ``GET .../decision``) unless ``learn`` (or its older name
        ``explore``): then the exploration rule picks (``GET .../explore``)."""
        if explore is not None:
            learn = explore
        self.check()
        trace = Trace(episode=self.new_episode())
        name: Optional[str] = self.start
        for index in range(max_steps):
            assert name is not None
            step, name = self.step(self.states[name], trace.episode, index, risk, learn, greedy_q,
                                   uniforms, last=index + 1 == max_steps)
            trace.steps.append(step)
            trace.total += step.duration
            if name is None:
                break
        return trace

    def flush(self) -> bool:
        """Tries to deliver the queued reports now; True when none is left."""
        return self.queue.flush(self.client)
