"""a3p: the Python client of a3pd (docs/clients.md).

    from a3p import Client
    a3p = Client("http://127.0.0.1:7433")
    a3p.report("pr2", "corridor", [{"state": "START", "approach": "tuck", "duration": 19.7}])
    print(a3p.decision("pr2", "corridor", "START", risk=0.1)["approach"])

Client: the typed API; ReportQueue: reports that survive the robot process; TaskMachine with
LearningState / PlainState: the paper's StateMachineRL; a3p.smach_state: the same as smach.States.
"""
from .client import A3PError, Client, ProblemError, Unreachable
from .machine import LearningState, PlainState, Step, StepResult, TaskMachine, Trace
from .queue import ReportQueue

__version__ = "0.1.0"
__all__ = [
    "A3PError", "Client", "ProblemError", "Unreachable", "ReportQueue",
    "LearningState", "PlainState", "Step", "StepResult", "TaskMachine", "Trace",
]
