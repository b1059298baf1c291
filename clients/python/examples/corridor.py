#!/usr/bin/env python3
"""The paper's corridor (domains/corridor.json) learned by a Python TaskMachine over HTTP.

    python3 examples/corridor.py --server http://127.0.0.1:7433 --episodes 2000

Each approach is a callable that samples its duration from the domain file (seeded), so runs
are repeatable; the machine asks a3pd which approach to explore, reports each step through a
durable queue (--queue FILE), and the daemon learns the policies of the paper: at r = 1 tuck the
arms and take the shortcut, at r = 0 keep them and take the corridor.
"""
import argparse
import json
import os
import random
import sys

from a3p import Client, LearningState, StepResult, TaskMachine

HERE = os.path.dirname(os.path.abspath(__file__))
DOMAIN = os.path.join(HERE, "..", "..", "..", "domains", "corridor.json")


def approach(rng, spec):
    """A callable that draws one outcome of `spec` (a mode by its probability, then a normal)."""
    modes = spec["modes"]
    nexts = spec.get("next", {})

    def run():
        u = rng.random()
        mode = modes[-1]
        for m in modes:
            u -= m["probability"]
            if u < 0:
                mode = m
                break
        duration = max(rng.gauss(mode["mean"], mode["sd"]), 1e-3)
        target = next(iter(nexts), "end")  # the corridor's transitions are certain
        return StepResult(target, duration)

    return run


def build(client, robot, task, domain, rng, queue=None):
    machine = TaskMachine(client, robot, task, queue)
    for s in domain["states"]:
        approaches = {a["approach"]: approach(rng, a) for a in s["approaches"]}
        labels = {t for a in s["approaches"] for t in a.get("next", {})} or {"end"}
        transitions = {label: (None if label == "end" else label) for label in labels}
        machine.add(LearningState(s["state"], approaches, transitions), start=s["state"] == domain["start"])
    return machine


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--server", default=os.environ.get("A3P_SERVER", "http://127.0.0.1:7433"))
    p.add_argument("--robot", default="pr2-py")
    p.add_argument("--task", default="corridor")
    p.add_argument("--episodes", type=int, default=2000)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--queue", default=None, help="SQLite file of the report queue (durable)")
    p.add_argument("--domain", default=DOMAIN)
    a = p.parse_args(argv)
    rng = random.Random(a.seed)
    with open(a.domain) as f:
        domain = json.load(f)
    machine = build(Client(a.server), a.robot, a.task, domain, rng, a.queue)
    draws = random.Random(a.seed + 1)
    for _ in range(a.episodes):
        machine.run(risk=1.0, explore=True, greedy_q=True, uniforms=lambda: (draws.random(), draws.random()))
    left = not machine.flush()
    print(f"{a.episodes} episodes; {len(machine.queue)} reports still queued" if left else f"{a.episodes} episodes")
    return 1 if left else 0


if __name__ == "__main__":
    sys.exit(main())
