#!/usr/bin/env python3
"""Every ```sh block of README.md and docs/*.md runs as written (ctest Docs.examples).

A ```sh block is an example a reader types; a synopsis of options is a ```text block. Each
block runs in one bash (`-euo pipefail`), in a scratch folder holding a link to this build's
build/ (the docs' `build/bin/a3p`) and with build/bin first on PATH (their `a3p`, `a3pd`),
inside a private network namespace (`unshare -rn`: only a loopback, so the docs' own port 7433
and `0.0.0.0` reach nothing and collide with nothing). A command that starts a3pd to serve runs
until it says "listening on", then is stopped with SIGTERM and must exit 0.

A block may be preceded by a comment for this check, unseen by readers:
  <!-- docs-test: daemon=open -->           an a3pd without tokens on 127.0.0.1:7433
  <!-- docs-test: daemon=admin -->          one with an admin token, A3P_TOKEN set to it
  <!-- docs-test: sub WORD=COMMAND -->      WORD in the block replaced by COMMAND's output,
                                            run when its line runs (an id the reader copies);
                                            last, after any other option and a ';'.
Blocks run elsewhere are listed in ELSEWHERE with where they run.
"""
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BUILD = os.environ.get("A3P_BUILD_DIR", os.path.join(ROOT, "build"))

# (file, heading of the section or a block's first line): why it does not run here.
ELSEWHERE = {
    ("README.md", "./scripts/demo.sh"): "the README's two commands: CI runs them (.ci/run)",
    ("README.md", "A3P_TARGETS=reproduce"):
        "a build (scripts/build.sh, as the suite's own); reproduce runs in ClientsTest.Reproduction*",
    ("docs/reproduction.md", "A3P_TARGETS=reproduce"):
        "a build (scripts/build.sh, as the suite's own); reproduce runs in ClientsTest.Reproduction*",
    ("docs/ops.md", "## Deploying"): "containers: scripts/docs-deploying-test.sh (Container.image)",
}

BLOCK = re.compile(r"(?:<!-- docs-test: (?P<opts>.*?) -->\n)?```sh\n(?P<body>.*?)```", re.S)
SERVE = re.compile(r"^(?:build/bin/)?a3pd\b(?!.*--(?:help|version|restore))")

PRELUDE = r"""
serve() {  # serve LOG PID: the command before it, in the background, until it listens
  { set +x; } 2>/dev/null
  local log="$1" pid="$2" i
  for i in $(seq 300); do
    grep -q 'listening on' "$log" 2>/dev/null && break
    kill -0 "$pid" 2>/dev/null || { cat "$log" >&2; wait "$pid"; return 1; }
    sleep 0.1
  done
  grep -q 'listening on' "$log" || { echo "no 'listening on' in 30 s" >&2; return 1; }
  cat "$log"
  kill -TERM "$pid"
  wait "$pid"
  set -x
}
"""


def sections(text):
    """(line number, heading of the ## section it is in) for each offset's line."""
    heads = [(m.start(), m.group(0)) for m in re.finditer(r"^## .*$", text, re.M)]
    def heading(offset):
        current = ""
        for start, h in heads:
            if start > offset:
                break
            current = h
        return current
    return heading


def commands(body):
    """The block's lines joined where they continue with a trailing backslash."""
    out, current = [], ""
    for line in body.splitlines():
        current += line + "\n"
        if not line.rstrip().endswith("\\"):
            out.append(current)
            current = ""
    if current:
        out.append(current)
    return out


def script_for(body):
    parts, n = [PRELUDE], 0
    for cmd in commands(body):
        if SERVE.match(cmd.strip()):
            n += 1
            parts.append(f"(\n{cmd})> serve{n}.log 2>&1 &\nserve serve{n}.log $!\n")
        else:
            parts.append(cmd)
    return "".join(parts)


DAEMON = r"""
set -euo pipefail
ip link set lo up
mkdir -p .daemon
token="a3p_docs_$(head -c 24 /dev/urandom | od -An -tx1 | tr -d ' \n')"
args=(--listen 127.0.0.1:7433 --db .daemon/a3p.db)
if [ "$MODE" = admin ]; then
  printf '%s\n' "$token" > .daemon/admin.token
  args+=(--admin-token-file .daemon/admin.token)
  export A3P_TOKEN="$token"
fi
a3pd "${args[@]}" > .daemon/out.log 2>&1 &
daemon=$!
trap 'kill -TERM $daemon 2>/dev/null; wait $daemon' EXIT
for i in $(seq 300); do grep -q 'listening on' .daemon/out.log && break; sleep 0.1; done
"""


def run_block(where, opts, body):
    mode, subs = None, []
    opts = (opts or "").strip()
    while opts:
        if opts.startswith("sub "):  # the rest is WORD=COMMAND (which may hold ';')
            word, command = opts[4:].split("=", 1)
            subs.append((word.strip(), command.strip()))
            break
        opt, _, opts = opts.partition(";")
        opt, opts = opt.strip(), opts.strip()
        if opt.startswith("daemon="):
            mode = opt.split("=", 1)[1]
        else:
            return f"unknown docs-test option {opt!r}"
    with tempfile.TemporaryDirectory(prefix="a3p-docs-") as tmp:
        os.symlink(BUILD, os.path.join(tmp, "build"))
        os.symlink(os.path.join(ROOT, "domains"), os.path.join(tmp, "domains"))
        os.symlink(os.path.join(ROOT, "scripts"), os.path.join(tmp, "scripts"))
        inner = "set -euo pipefail\nip link set lo up\n"
        if mode:
            inner = DAEMON.replace("$MODE", mode)
        block = script_for(body)
        for word, command in subs:  # run where the word is, when its line runs
            block = block.replace(word, f'"$({command})"')
        inner += "set -x\n" + block
        open(os.path.join(tmp, "block.sh"), "w").write(inner)
        env = dict(os.environ, PATH=f"{BUILD}/bin:{os.environ['PATH']}")
        for k in ("A3P_SERVER", "A3P_TOKEN", "A3P_CA_FILE", "A3P_ADDRESS_FILE", "A3P_LISTEN"):
            env.pop(k, None)
        try:
            r = subprocess.run(["unshare", "-rn", "bash", "block.sh"], cwd=tmp, env=env,
                               capture_output=True, text=True, timeout=120)
        except subprocess.TimeoutExpired:
            return "did not finish within 120 s"
        if r.returncode != 0:
            return f"exit {r.returncode}\n" + (r.stdout + r.stderr)[-3000:]
    return None


def main():
    if subprocess.run(["unshare", "-rn", "true"], capture_output=True).returncode != 0:
        print("docs examples: `unshare -rn` failed: the examples run in a private network "
              "namespace (user namespaces must be allowed: sysctl kernel.unprivileged_userns_clone=1)")
        return 1
    files = ["README.md"] + sorted("docs/" + f for f in os.listdir(os.path.join(ROOT, "docs"))
                                   if f.endswith(".md"))
    ran = skipped = failed = 0
    for name in files:
        text = open(os.path.join(ROOT, name)).read()
        heading = sections(text)
        for m in BLOCK.finditer(text):
            line = text[:m.start("body")].count("\n")
            body = m.group("body")
            first = body.splitlines()[0] if body.strip() else ""
            why = next((w for (f, key), w in ELSEWHERE.items() if f == name and
                        (first.startswith(key) or heading(m.start()) == key)), None)
            if why:
                print(f"  elsewhere  {name}:{line}  ({why})")
                skipped += 1
                continue
            error = run_block(f"{name}:{line}", m.group("opts"), body)
            if error:
                failed += 1
                print(f"  FAILED     {name}:{line}  {first}\n" +
                      "\n".join("      " + l for l in error.splitlines()))
            else:
                ran += 1
                print(f"  ok         {name}:{line}  {first}")
    print(f"docs examples: {ran} ran, {failed} failed, {skipped} run elsewhere")
    return 1 if failed or ran == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
