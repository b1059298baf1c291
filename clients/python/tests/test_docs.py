"""The first Python block of docs/clients.md runs as it is against a daemon (the newcomer's
10-line script)."""
import os
import re

from conftest import ROOT


def test_the_docs_script_runs(daemon, tmp_path, monkeypatch, capsys):
    text = open(os.path.join(ROOT, "docs", "clients.md"), encoding="utf-8").read()
    block = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    assert len(block.strip().splitlines()) <= 12
    monkeypatch.chdir(tmp_path)  # its queue file lands here
    exec(compile(block.replace("http://127.0.0.1:7433", daemon.url), "docs/clients.md", "exec"), {})
    printed = capsys.readouterr().out.split()
    assert printed[0] == "auto" and printed[1] in ("auto", "tele")
