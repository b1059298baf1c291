"""A SMACH-style task state machine whose learning states ask a3pd which approach to take (the
paper's Fig. 2, StateMachineRL), like the C++ a3p::client::TaskMachine.

    machine = TaskMachine(Client(), "pr2", "corridor", queue="pr2-reports.db")
    machine.add(LearningState("NAV", {"auto": nav_auto, "tele": nav_tele}, {"done": "TASK"}))
    machine.add(PlainState("OPEN_DOOR", open_door, {"done": "TASK"}))
    machine.add(LearningState("TASK", {"auto": turn_knob}, {"done": None}))
    trace = machine.run(risk=0.1)

An approach (or a plain state's action) is a callable returning its outcome label, or a
StepResult (label and, for simulations, the duration); the label picks the transition (None ends
the task). Each step is timed (time.monotonic) unless its result says how long it took, and
reported within its episode: the daemon adds a plain state's time to the learning state before it.

When the daemon cannot be reached the machine still runs: a learning state takes its default
approach (the first, unless ``default`` names another) and the reports wait in the queue (a
ReportQueue; durable when given a file), resent in order with the same report ids.
"""
from __future__ import annotations

import time
import uuid
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Mapping, Optional, Tuple, Union

from .client import A3PError, Client, ProblemError
from .queue import ReportQueue
from .types import Outcome

__all__ = ["StepResult", "LearningState", "PlainState", "TaskMachine", "Step", "Trace"]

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
    fallback: bool = False  # the daemon was away: the default approach was taken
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
            return state.default or names[0], True
        except A3PError:
            return state.default or names[0], True

    def new_episode(self) -> str:
        """Sends what an earlier run (or process) left, then names a new episode."""
        self.queue.flush(self.client)
        return f"ep-{self._run}-{self.queue.counter('episodes')}"

    def step(self, state: Union[LearningState, PlainState], episode: str, index: int, risk: float,
             explore: bool = True, greedy_q: bool = False,
             uniforms: Optional[Callable[[], Tuple[float, float]]] = None,
             last: bool = False) -> Tuple[Step, Optional[str]]:
        """Runs step ``index`` of ``episode`` in ``state``: chooses the approach (a learning
        state), acts, times it, queues its report (durable) and sends it. Returns the step and the
        state it leads to (None: the end; ``last`` ends the episode anyway)."""
        approach: Optional[str] = None
        fallback = False
        if isinstance(state, LearningState):
            approach, fallback = self.choose(state, risk, explore, greedy_q, uniforms)
            action = state.approaches.get(approach) or state.approaches[state.default or ""]
        else:
            action = state.action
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
                            "episode": episode, "report_id": f"{episode}-{index}"}
        if approach is not None:
            outcome["approach"] = approach
        if target is None or last:
            outcome["end"] = True
        self.queue.put(self.robot, self.task, outcome)  # durable before it is sent
        delivered = self.queue.flush(self.client)
        return Step(state.name, approach, result.outcome, duration, fallback, not delivered), \
            (None if last else target)

    def run(self, risk: float = 0.0, explore: bool = True, greedy_q: bool = False,
            uniforms: Optional[Callable[[], Tuple[float, float]]] = None, max_steps: int = 1000) -> Trace:
        """Runs one episode from the start state and reports each step."""
        self.check()
        trace = Trace(episode=self.new_episode())
        name: Optional[str] = self.start
        for index in range(max_steps):
            assert name is not None
            step, name = self.step(self.states[name], trace.episode, index, risk, explore, greedy_q,
                                   uniforms, last=index + 1 == max_steps)
            trace.steps.append(step)
            trace.total += step.duration
            if name is None:
                break
        return trace

    def flush(self) -> bool:
        """Tries to deliver the queued reports now; True when none is left."""
        return self.queue.flush(self.client)
