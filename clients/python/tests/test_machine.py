"""The Python TaskMachine against a real daemon: the corridor learned through it reaches the
paper's policies; a daemon away costs no report; a robot process and the daemon both killed
mid-run and restarted learn every step exactly once."""
import os
import signal
import sqlite3
import subprocess
import sys
import time
import types

import corridor  # examples/corridor.py
from a3p import Client, LearningState, PlainState, ReportQueue, StepResult, TaskMachine

EXAMPLE = os.path.join(os.path.dirname(corridor.__file__), "corridor.py")


def test_the_corridor_learned_through_the_python_machine_reaches_the_papers_policies(daemon):
    # The paper's experiment reaches its policies within 2,000 episodes; so must this.
    assert corridor.main(["--server", daemon.url, "--episodes", "2000", "--seed", "7"]) == 0
    c = Client(daemon.url)
    assert c.policy("pr2-py", "corridor", 1.0)["policy"] == {"START": "tuck", "NAV_PACKED": "auto", "TASK": "auto"}
    assert c.policy("pr2-py", "corridor", 0.0)["policy"] == {"START": "keep", "NAV_UNPACKED": "auto", "TASK": "auto"}
    table = c.table("pr2-py", "corridor")
    assert table["outcomes"] == 6000  # three steps an episode, each once


def test_plain_states_timing_and_a_daemon_away(daemon, tmp_path):
    c = Client(daemon.url, retries=0)
    m = TaskMachine(c, "pr2", "fig2", str(tmp_path / "q.db"))
    m.add(LearningState("NAV", {"auto": lambda: StepResult("done", 5.0), "tele": lambda: "done"},
                        {"done": "REPORT"}), start=True)
    m.add(PlainState("REPORT", lambda: time.sleep(0.01) or "done", {"done": None}))
    trace = m.run(risk=0.5)
    assert [s.state for s in trace.steps] == ["NAV", "REPORT"]
    assert trace.steps[1].approach is None and trace.steps[1].duration >= 0.01
    assert not any(s.fallback or s.queued for s in trace.steps)
    daemon.kill9()
    away = m.run(risk=0.5)
    assert away.steps[0].fallback and away.steps[0].approach == "auto"  # the default
    assert all(s.queued for s in away.steps) and len(m.queue) == 2
    daemon.start()
    assert m.flush() and len(m.queue) == 0
    assert c.table("pr2", "fig2")["outcomes"] == 2  # the learning steps (a plain state's time goes to NAV)


def test_a_refused_report_does_not_block_the_queue(daemon):
    q = ReportQueue()
    c = Client(daemon.url)
    q.put("pr2", "t", {"state": "S", "approach": "a", "duration": 1.0, "report_id": "ok-1"})
    q.put("pr2", "t", {"state": "S", "approach": "a", "duration": -5.0, "report_id": "bad"})
    q.put("pr2", "t", {"state": "S", "approach": "a", "duration": 2.0, "report_id": "ok-2"})
    assert q.flush(c)
    assert c.table("pr2", "t")["outcomes"] == 2
    [(robot, task, outcome, reason)] = q.refused()
    assert outcome["report_id"] == "bad" and "duration" in reason


def _robot(daemon_url, queue, episodes, seed):
    return subprocess.Popen([sys.executable, EXAMPLE, "--server", daemon_url, "--episodes", str(episodes),
                             "--seed", str(seed), "--queue", queue, "--robot", "crash"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _queued(queue):
    """Steps the robot process has queued so far (read-only: it is writing the file)."""
    if not os.path.exists(queue):
        return 0
    db = sqlite3.connect(f"file:{queue}?mode=ro", uri=True, timeout=5)
    try:
        row = db.execute("SELECT value FROM meta WHERE key = 'queued'").fetchone()
        return int(row[0]) if row else 0
    except sqlite3.OperationalError:  # the tables are not made yet
        return 0
    finally:
        db.close()


def _wait_for(queue, steps, seconds=60):
    deadline = time.monotonic() + seconds
    while _queued(queue) < steps:
        assert time.monotonic() < deadline, f"the robot queued {_queued(queue)} of {steps} steps in {seconds} s"
        time.sleep(0.02)


def test_killing_the_daemon_and_the_robot_mid_run_loses_nothing_and_counts_nothing_twice(daemon, tmp_path):
    queue = str(tmp_path / "robot-queue.db")
    # Round 1: the robot learns; the daemon is killed under it, the robot keeps running on its
    # defaults and queueing, then is killed too, mid-run.
    robot = _robot(daemon.url, queue, 100000, 1)
    _wait_for(queue, 150)
    daemon.kill9()
    _wait_for(queue, _queued(queue) + 30)
    robot.send_signal(signal.SIGKILL)
    robot.wait(10)
    # Round 2: both come back; the robot sends what it left first, then learns on.
    daemon.start()
    robot = _robot(daemon.url, queue, 100000, 2)
    _wait_for(queue, _queued(queue) + 150)
    robot.send_signal(signal.SIGKILL)
    robot.wait(10)
    # Round 3: a run to the end, which delivers everything.
    assert _robot(daemon.url, queue, 5, 3).wait(60) == 0
    q = ReportQueue(queue)
    assert len(q) == 0
    queued = q.queued_total()
    assert queued >= 330
    # A kill inside an episode cuts it: its last step waits for a successor that never came
    # (the next process starts a new episode), so it is logged but not learned; the queue counts
    # such episodes (a kill between two episodes cuts none). Everything else is learned, once.
    cut = q.abandoned_total()
    assert cut <= 2
    learned = Client(daemon.url).table("crash", "corridor")["outcomes"]
    assert learned == queued - cut, f"{queued} steps queued by the robot, {cut} cut, {learned} learned"


def test_as_smach_states(daemon, monkeypatch):
    # smach is ROS's: a stand-in with its State interface shows the wiring.
    class State:
        def __init__(self, outcomes):
            self.outcomes = outcomes

    monkeypatch.setitem(sys.modules, "smach", types.SimpleNamespace(State=State))
    from a3p.smach_state import Episode

    episode = Episode(Client(daemon.url), "pr2", "fig2", risk=0.1)
    nav = episode.state(LearningState("START_NAV", {"NavTele": lambda: "NAV_COMPLETE",
                                                    "NavAuto": lambda: StepResult("NAV_COMPLETE", 3.0)},
                                      {"NAV_COMPLETE": "REPORT", "NAV_FAIL": None}))
    report = episode.state(PlainState("REPORT", lambda: "done", {"done": None}))
    assert sorted(nav.outcomes) == ["NAV_COMPLETE", "NAV_FAIL"]
    for _ in range(10):  # SMACH runs the states; one episode each time
        assert nav.execute(None) == "NAV_COMPLETE"
        assert report.execute(None) == "done"
    assert Client(daemon.url).table("pr2", "fig2")["outcomes"] == 10  # one learning step an episode


def test_reports_refused_for_their_token_wait_for_a_working_one_and_are_learned(make_daemon, tmp_path, caplog):
    d = make_daemon("--new-admin-token")
    admin = Client(d.url, token=d.token)
    robot_token = admin.create_token("robot:pr2")["token"]
    for token in (None, "a3p_" + "x" * 43, admin.create_token("robot:other")["token"]):
        c = Client(d.url, token=token, retries=0)
        m = TaskMachine(c, "pr2", "door", str(tmp_path / "q.db"))
        m.add(LearningState("OPEN", {"auto": lambda: StepResult("done", 4.0)}, {"done": None}))
        with caplog.at_level("ERROR", logger="a3p"):
            for _ in range(3):
                step = m.run(risk=0.5).steps[0]
                assert step.fallback and step.queued  # the robot goes on; the report waits
        assert m.credentials_problem is not None and m.credentials_problem.status in (401, 403)
        assert m.queue.refused() == [], "a report refused for its token was set aside"
        assert "credentials" in caplog.text and ("token" in caplog.text)
        m.queue.close()
    assert len(ReportQueue(str(tmp_path / "q.db"))) == 9
    # The token fixed: the next run sends every waiting report first, with no other action.
    fixed = TaskMachine(Client(d.url, token=robot_token), "pr2", "door", str(tmp_path / "q.db"))
    fixed.add(LearningState("OPEN", {"auto": lambda: StepResult("done", 4.0)}, {"done": None}))
    assert not fixed.run(risk=0.5).steps[0].queued
    assert len(fixed.queue) == 0 and fixed.credentials_problem is None
    assert admin.table("pr2", "door")["outcomes"] == 10
    assert fixed.queue.credential_refusals_total() >= 9


def test_a_report_refused_for_its_content_is_set_aside_and_the_rest_goes_on(daemon, tmp_path):
    q = ReportQueue(str(tmp_path / "q.db"))
    q.put("pr2", "t", {"state": "S", "approach": "a", "duration": 3.0, "report_id": "r1"})
    q.put("pr2", "t", {"state": "S", "approach": "a", "duration": -1.0, "report_id": "r2"})
    q.put("pr2", "t", {"state": "S", "approach": "a", "duration": 4.0, "report_id": "r3"})
    assert q.flush(Client(daemon.url))
    refused = q.refused()
    assert [o["report_id"] for _, _, o, _ in refused] == ["r2"] and "duration" in refused[0][3]
    assert Client(daemon.url).table("pr2", "t")["outcomes"] == 2


def test_history_shows_when_the_robot_acted_not_when_its_report_arrived(daemon, monkeypatch):
    # The step happens at a fixed past instant (the robot's clock, as a queue flushed after an
    # outage would carry it); the daemon dates the point by it and keeps the arrival beside.
    import a3p.machine
    acted = 1767225600.0  # 2026-01-01T00:00:00Z
    monkeypatch.setattr(a3p.machine.time, "time", lambda: acted)
    m = TaskMachine(Client(daemon.url), "pr2", "door")
    m.add(LearningState("OPEN", {"auto": lambda: StepResult("done", 4.0)}, {"done": None}))
    m.run(risk=0.5)
    monkeypatch.undo()
    point = Client(daemon.url).history("pr2", "door")["points"][-1]
    assert point["at"] == "2026-01-01T00:00:00.000Z"
    assert point["received_at"] > "2026-12-01", point
    summary = Client(daemon.url).summary()["task_list"][0]
    assert summary["last_at"] == "2026-01-01T00:00:00.000Z"


def test_a_robot_acting_at_r_takes_the_policys_approach_and_learning_pays_only_epsilon(daemon, tmp_path):
    # steady: 30 s; risky: 25 s, but 10 % of the time 200 s. At r = 0.1 the answer is clear
    # (their 95 % CVaR intervals are far apart, 400 samples each).
    import random
    rng = random.Random(11)
    c = Client(daemon.url)
    batch = []
    for _ in range(400):
        batch.append({"state": "S", "approach": "steady", "duration": rng.gauss(30, 1)})
        risky = rng.gauss(200, 5) if rng.random() < 0.1 else rng.gauss(25, 1)
        batch.append({"state": "S", "approach": "risky", "duration": risky})
    c.report("pr2", "door", batch)
    assert c.decision("pr2", "door", "S", risk=0.1)["approach"] == "steady"
    m = TaskMachine(c, "pr2", "door", str(tmp_path / "q.db"))
    m.add(LearningState("S", {"steady": lambda: StepResult("done", 30.0),
                              "risky": lambda: StepResult("done", 25.0)}, {"done": None}))
    acting = [m.run(risk=0.1).steps[0].approach for _ in range(100)]
    assert acting.count("steady") == 100  # acting: the policy's approach, always
    learning = [m.run(risk=0.1, learn=True).steps[0].approach for _ in range(200)]
    # Learning explores the settled approach by epsilon's share only (p = 0.05 per episode;
    # without settling ~0.32). Failure budget 1e-6: at most 0.05 + 4.9 * sqrt(0.05 * 0.95 / 200).
    assert learning.count("risky") <= 25, learning.count("risky")
