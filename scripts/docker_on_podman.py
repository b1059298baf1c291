#!/usr/bin/env python3
"""`docker` for the project's container tests on a machine with podman and no Docker engine.

The tests run docs/ops.md's commands as a reader types them (`docker build`, `docker run -p`,
`docker compose -f docker/compose.yaml -p a3p up -d --build --wait`, ...). Here podman runs
them, on the host network (this sandbox has no bridge networks) and without systemd (no health
check timers). This shim is the whole translation, so a command the docs get wrong still fails:

- build: `--format docker` (keeps HEALTHCHECK), `--network host`, and this machine's CA bundle
  as the `ca_bundle` build secret (npm behind a TLS-inspecting proxy).
- run: each `-p HOST:PORT:TARGET` becomes the service listening on HOST:PORT itself (LISTEN
  says how each of our images is told its address).
- compose: the file as `docker-compose config` resolves it, moved onto the host network:
  published ports become listen addresses; an unpublished service gets a free loopback port
  and other services' references to it (environment, mounted config files) point there. Run by
  docker-compose against podman's Docker API (`podman system service`, started once per state
  folder), with a loop that runs the project's health checks every second. `--build` builds
  the images with podman; `--wait` waits until every container is healthy (or running, without
  a check). `run` and `exec` get `-T` when stdin is not a terminal (as Compose v2 does).
- anything else goes to podman as it is.

State (the socket, the resolved files, the chosen ports) lives in $A3P_SHIM_STATE; `docker
shim-stop` ends the service and the health loop.
"""
import json
import os
import signal
import socket
import subprocess
import sys
import time

import yaml

STATE = os.environ.get("A3P_SHIM_STATE", "/tmp/a3p-docker-shim")
CA_BUNDLE = "/etc/ssl/certs/ca-certificates.crt"

# How each of the project's images is told where to listen, by its compose service name: an
# environment variable, or a command-line flag. (`docker run` is only ever given a3pd's image.)
LISTEN = {
    "a3pd": ("env", "A3P_LISTEN"),
    "edge": ("env", "A3P_EDGE_LISTEN"),
    "prometheus": ("flag", "--web.listen-address"),
}

# `podman run` options that take a value (the shim must find the image among the arguments).
RUN_VALUE_OPTIONS = {"--name", "-v", "--volume", "-e", "--env", "--entrypoint", "-u", "--user",
                     "-p", "--publish", "-w", "--workdir", "--network", "--tmpfs", "--mount"}


def die(message):
    sys.stderr.write(f"docker (podman shim): {message}\n")
    sys.exit(125)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run(cmd, **kw):
    return subprocess.run(cmd, check=False, **kw).returncode


def build_flags():
    flags = ["--format", "docker", "--network", "host"]
    if os.path.exists(CA_BUNDLE) and os.path.getsize(CA_BUNDLE) > 0:
        flags += ["--secret", f"id=ca_bundle,src={CA_BUNDLE}"]
    return flags


def host_listen(mapping):
    """'127.0.0.1:7433:7433' (or a dict from `config`) -> ('127.0.0.1:7433', '7433')."""
    if isinstance(mapping, dict):
        ip = mapping.get("host_ip", "0.0.0.0")
        return f"{ip}:{mapping['published']}", str(mapping["target"])
    parts = str(mapping).split(":")
    if len(parts) == 3:
        return f"{parts[0]}:{parts[1]}", parts[2]
    if len(parts) == 2:
        return f"0.0.0.0:{parts[0]}", parts[1]
    die(f"a port mapping without a host port: {mapping}")


# ---- docker build / run --------------------------------------------------------------------


def docker_run(args):
    """`docker run ... -p A:P:T ... IMAGE [ARGS]`: -p replaced by the image listening on A:P."""
    out, listen, i = [], None, 0
    while i < len(args):
        a = args[i]
        if not a.startswith("-"):
            break
        name, _, inline = a.partition("=")
        takes_value = name in RUN_VALUE_OPTIONS and not inline
        value = args[i + 1] if takes_value else inline
        if name in ("-p", "--publish"):
            listen = host_listen(value)[0]
        else:
            out += args[i:i + 2] if takes_value else [a]
        i += 2 if takes_value else 1
    if i >= len(args):
        die("docker run without an image")
    if listen:
        out += ["-e", f"A3P_LISTEN={listen}"]
    return ["podman", "run", "--network", "host"] + out + args[i:]


# ---- podman's Docker API, and the health checks -------------------------------------------


def service_socket():
    sock = os.path.join(STATE, "podman.sock")
    pid_file = os.path.join(STATE, "service.pid")
    if os.path.exists(pid_file):
        try:
            os.kill(int(open(pid_file).read()), 0)
            return sock
        except (OSError, ValueError):
            pass
    log = open(os.path.join(STATE, "podman-service.log"), "a")
    service = subprocess.Popen(["podman", "system", "service", "--time=0", f"unix://{sock}"],
                               stdout=log, stderr=log, start_new_session=True)
    open(pid_file, "w").write(str(service.pid))
    deadline = time.monotonic() + 10
    while not os.path.exists(sock):
        if time.monotonic() > deadline:
            die("podman system service did not make its socket within 10 s")
        time.sleep(0.1)
    loop = subprocess.Popen([sys.executable, __file__, "shim-health-loop", str(service.pid)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    open(os.path.join(STATE, "health.pid"), "w").write(str(loop.pid))
    return sock


def health_loop(service_pid):
    """Without systemd podman runs health checks only when asked: ask, every second."""
    while True:
        try:
            os.kill(service_pid, 0)
        except OSError:
            return
        names = subprocess.run(["podman", "ps", "--filter", "label=com.docker.compose.project",
                                "--format", "{{.Names}}"], capture_output=True, text=True).stdout
        for name in names.split():
            subprocess.run(["podman", "healthcheck", "run", name], capture_output=True)
        time.sleep(1)


def shim_stop():
    for name in ("health.pid", "service.pid"):
        path = os.path.join(STATE, name)
        if os.path.exists(path):
            try:
                os.kill(int(open(path).read()), signal.SIGTERM)
            except (OSError, ValueError):
                pass
            os.remove(path)
    return 0


# ---- compose --------------------------------------------------------------------------------


def resolved_file(files, project, profiles, remake, rebuild):
    """The compose file for `project` on the host network: made at `up` (and when missing), kept
    for the project's later commands; the ports chosen for it are kept across `up`s."""
    path = os.path.join(STATE, f"compose-{project}.yaml")
    if os.path.exists(path) and not remake:
        return path
    cmd = ["docker-compose"] + sum((["-f", f] for f in files), []) + ["-p", project]
    cmd += sum((["--profile", p] for p in profiles), []) + ["config"]
    text = subprocess.run(cmd, capture_output=True, text=True)
    if text.returncode != 0:
        sys.stderr.write(text.stderr)
        sys.exit(text.returncode)
    c = yaml.safe_load(text.stdout)
    ports_file = os.path.join(STATE, f"ports-{project}.json")
    chosen = json.load(open(ports_file)) if os.path.exists(ports_file) else {}
    listen, refs = {}, {}
    for name, s in c["services"].items():
        published = s.get("ports") or []
        if published:
            listen[name] = host_listen(published[0])[0]
        else:
            chosen.setdefault(name, free_port())
            listen[name] = f"127.0.0.1:{chosen[name]}"
            for target in expose_targets(s):
                refs[f"{name}:{target}"] = listen[name]
    json.dump(chosen, open(ports_file, "w"))
    for name, s in c["services"].items():
        build = s.pop("build", None)
        s.pop("ports", None)
        s.pop("networks", None)
        s["network_mode"] = "host"
        if build is not None and (rebuild or run(["podman", "image", "exists", s["image"]]) != 0):
            dockerfile = os.path.join(build["context"], build.get("dockerfile", "Dockerfile"))
            if run(["podman", "build", "-q"] + build_flags() + ["-f", dockerfile, "-t",
                                                                 s["image"], build["context"]],
                   stdout=subprocess.DEVNULL) != 0:
                die(f"building {name}'s image failed")
        kind, key = LISTEN.get(name, (None, None))
        env = s.setdefault("environment", {})
        if kind == "env":
            env[key] = listen[name]
        elif kind == "flag":
            s["command"] = with_flag(image_cmd(s["image"], s.get("command")), key, listen[name])
        for k, v in list(env.items()):
            env[k] = replace_refs(str(v), refs)
        s["volumes"] = [rewrite_volume(v, refs, project) for v in s.get("volumes", [])]
    c.pop("networks", None)
    yaml.safe_dump(c, open(path, "w"))
    return path


def expose_targets(service):
    """The ports other services reach `service` on: its LISTEN default (a3pd: 7433)."""
    image = service.get("image", "")
    out = subprocess.run(["podman", "image", "inspect", "-f", "{{json .Config.ExposedPorts}}",
                          image], capture_output=True, text=True).stdout.strip()
    try:
        return [p.split("/")[0] for p in (json.loads(out) or {})]
    except json.JSONDecodeError:
        return []


def replace_refs(text, refs):
    for ref, to in refs.items():
        text = text.replace(ref, to)
    return text


def rewrite_volume(v, refs, project):
    """A bind-mounted folder of config files naming another service: a copy that names its
    loopback address instead. (`config` writes volumes as "SRC:DST[:MODE]" or as mappings.)"""
    src = v.get("source") if isinstance(v, dict) else str(v).split(":")[0]
    if not src or not src.startswith("/") or not os.path.isdir(src):
        return v
    texts = {}
    for f in os.listdir(src):
        p = os.path.join(src, f)
        if os.path.isfile(p):
            texts[f] = open(p, errors="replace").read()
    if not any(replace_refs(t, refs) != t for t in texts.values()):
        return v
    copy = os.path.join(STATE, f"{project}-{os.path.basename(src)}")
    os.makedirs(copy, exist_ok=True)
    for f, t in texts.items():
        open(os.path.join(copy, f), "w").write(replace_refs(t, refs))
    os.chmod(copy, 0o755)
    if isinstance(v, dict):
        return dict(v, source=copy)
    return ":".join([copy] + str(v).split(":")[1:])


def image_cmd(image, command):
    if command:
        return list(command)
    out = subprocess.run(["podman", "image", "inspect", "-f", "{{json .Config.Cmd}}", image],
                         capture_output=True, text=True).stdout
    return json.loads(out) or []


def with_flag(cmd, flag, value):
    return [a for a in cmd if not a.startswith(flag + "=")] + [f"{flag}={value}"]


def project_containers(project):
    out = subprocess.run(["podman", "ps", "-a", "--filter",
                          f"label=com.docker.compose.project={project}", "--format", "json"],
                         capture_output=True, text=True).stdout
    return json.loads(out or "[]")


def wait_ready(project, budget=180):
    deadline = time.monotonic() + budget
    while time.monotonic() < deadline:
        ready = True
        for c in project_containers(project):
            name = c["Names"][0]
            health = subprocess.run(["podman", "inspect", "-f", "{{.State.Health.Status}}", name],
                                    capture_output=True, text=True).stdout.strip()
            if c.get("State") != "running":
                ready = False
            elif health not in ("", "<no value>", "healthy"):
                ready = ready and run(["podman", "healthcheck", "run", name],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) == 0
        if ready:
            return 0
        time.sleep(1)
    sys.stderr.write(f"docker compose up --wait: {project} not healthy within {budget} s\n")
    return 1


def compose(args):
    files, project, profiles, i = [], None, [], 0
    while i < len(args) and args[i].startswith("-"):
        if args[i] in ("-f", "--file"):
            files.append(args[i + 1])
        elif args[i] in ("-p", "--project-name"):
            project = args[i + 1]
        elif args[i] == "--profile":
            profiles.append(args[i + 1])
        else:
            die(f"compose option {args[i]} is not known to the shim")
        i += 2
    if i >= len(args):
        die("docker compose without a command")
    if not files:
        files = ["compose.yaml"]
    project = project or os.path.basename(os.path.dirname(os.path.abspath(files[0])))
    command, rest = args[i], args[i + 1:]
    wait = command == "up" and "--wait" in rest
    rebuild = command == "up" and "--build" in rest
    if command == "up":
        rest = [a for a in rest if a not in ("--wait", "--build")]
    if command in ("run", "exec") and not sys.stdin.isatty():
        rest = ["-T"] + rest
    if command in ("config", "version"):
        return run(["docker-compose"] + args)
    path = resolved_file(files, project, profiles, command == "up", rebuild)
    env = dict(os.environ, DOCKER_HOST=f"unix://{service_socket()}")
    cmd = ["docker-compose", "-p", project, "-f", path]
    cmd += sum((["--profile", p] for p in profiles), [])
    code = run(cmd + [command] + rest, env=env)
    if code == 0 and wait:
        code = wait_ready(project)
    return code


def main(argv):
    os.makedirs(STATE, exist_ok=True)
    if not argv:
        die("no command")
    if argv[0] == "shim-health-loop":
        return health_loop(int(argv[1]))
    if argv[0] == "shim-stop":
        return shim_stop()
    if argv[0] == "compose":
        return compose(argv[1:])
    if argv[0] == "build":
        return run(["podman", "build"] + build_flags() + argv[1:])
    if argv[0] == "run":
        return run(docker_run(argv[1:]))
    return run(["podman"] + argv)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]) or 0)
