"""LearningState and PlainState as ``smach.State``s, for robots whose task is already a SMACH
(or FlexBE-style) state machine. Needs ``smach`` (ROS); the rest of a3p does not.

    import smach
    from a3p import Client, LearningState, PlainState
    from a3p.smach_state import Episode

    episode = Episode(Client(), "pr2", "fig2", queue="pr2-reports.db", risk=0.1)
    sm = smach.StateMachine(outcomes=["done", "failed"])
    with sm:
        smach.StateMachine.add("START_NAV", episode.state(LearningState(
            "START_NAV", {"NavTele": nav_tele, "NavShared": nav_shared, "NavAuto": nav_auto},
            {"NAV_COMPLETE": "REPORT", "NAV_FAIL": None})),
            transitions={"NAV_COMPLETE": "REPORT", "NAV_FAIL": "failed"})
        smach.StateMachine.add("REPORT", episode.state(PlainState("REPORT", report, {"done": None})),
            transitions={"done": "done"})
    sm.execute()  # once per episode

Each wrapped state's outcomes are its transitions' labels (SMACH wires them); a label whose
transition is None ends the episode, so the next state run begins a new one. Steps are timed and
reported through the episode's queue exactly as TaskMachine does.
"""
from __future__ import annotations

from typing import Any, Optional, Union

from .client import Client
from .machine import LearningState, PlainState, TaskMachine
from .queue import ReportQueue

__all__ = ["Episode"]


class Episode:
    """The episodes of one SMACH machine: ids, step numbers and reports."""

    def __init__(self, client: Client, robot: str, task: str,
                 queue: Union[ReportQueue, str, None] = None, risk: float = 0.0,
                 learn: bool = False) -> None:
        """``learn``: explore (the exploration rule picks); else act at ``risk``."""
        self._machine = TaskMachine(client, robot, task, queue)
        self.risk = risk
        self.explore = learn
        self.id: Optional[str] = None
        self._index = 0

    def state(self, spec: Union[LearningState, PlainState]) -> Any:
        """A smach.State that runs ``spec`` (raises ImportError when smach is missing)."""
        import smach  # type: ignore[import]  # ROS's; imported here so a3p works without it

        episode = self

        class A3PState(smach.State):  # type: ignore[misc]
            def __init__(self) -> None:
                smach.State.__init__(self, outcomes=list(spec.transitions))

            def execute(self, userdata: Any) -> str:
                return episode.step(spec)

        return A3PState()

    def step(self, spec: Union[LearningState, PlainState]) -> str:
        """Runs one state: choose (a learning state), act, time, report; its outcome label."""
        if self.id is None:
            self.id = self._machine.new_episode()
            self._index = 0
        step, target = self._machine.step(spec, self.id, self._index, self.risk, self.explore)
        self._index += 1
        if target is None:
            self.id = None  # the next state run begins a new episode
        return step.outcome
