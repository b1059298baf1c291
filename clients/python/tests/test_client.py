"""The typed API against a real daemon: every call, errors as exceptions with the problem+json,
retries that count nothing twice, tokens."""
import io
import json
import subprocess
import time

import pytest

from a3p import Client, ProblemError, Unreachable


def test_report_decide_and_read_back(daemon):
    c = Client(daemon.url)
    outcomes = [{"state": "START", "approach": a, "duration": d}
                for a, d in [("tuck", 20.0), ("tuck", 21.0), ("keep", 2.0), ("keep", 2.5)]]
    ack = c.report("pr2", "t", outcomes)
    assert ack["accepted"] == 4
    d = c.decision("pr2", "t", "START", risk=0.0)
    assert d["approach"] == "keep"
    assert d["expected_time"] > 0 and "intervals" in d
    assert {a["approach"] for a in d["alternatives"]} == {"tuck", "keep"}
    assert c.decision("pr2", "t", "START", risk=1.0, explore=True)["approach"] in ("tuck", "keep")
    assert c.policy("pr2", "t", risk=0.5)["policy"] == {"START": "keep"}
    assert len(c.risk_curve("pr2", "t", steps=5)["points"]) == 5
    assert c.table("pr2", "t")["outcomes"] == 4
    assert c.history("pr2", "t")["outcomes"] == 4
    assert c.task("pr2", "t")["outcomes"] == 4
    assert [r["robot"] for r in c.robots()] == ["pr2"]
    assert [t["task"] for t in c.tasks("pr2")] == ["t"]
    assert c.summary()["outcomes"] == 4
    assert c.explore("pr2", "t", "START", uniforms=(0.99, 0.5))["approach"] in ("tuck", "keep")
    assert c.ready()


def test_a_resent_report_counts_once(daemon):
    c = Client(daemon.url)
    batch = [{"state": "S", "approach": "a", "duration": 3.0, "report_id": "r-1"}]
    assert c.report("pr2", "t", batch)["accepted"] == 1
    assert c.report("pr2", "t", batch) == {"accepted": 0, "duplicates": 1, "events": []}
    # report() gives an id to an outcome without one, so its own retries are safe too.
    assert c.report("pr2", "t", [{"state": "S", "approach": "a", "duration": 3.5}])["accepted"] == 1
    assert c.table("pr2", "t")["outcomes"] == 2


def test_episodes_definitions_and_imports(daemon):
    c = Client(daemon.url)
    c.put_task("pr2", "pick", {"profile": "paper", "start": "PICK",
                               "states": [{"state": "PICK", "approaches": ["auto", "tele"]},
                                          {"state": "PLACE", "approaches": ["auto"], "terminal": True}]})
    ack = c.report_episode("pr2", "pick", "ep-1", [{"state": "PICK", "approach": "auto", "duration": 9.0},
                                                   {"state": "PLACE", "approach": "auto", "duration": 4.0}])
    assert ack["accepted"] == 2
    assert c.task("pr2", "pick")["definition"]["start"] == "PICK"
    # Excel's CSV (a byte order mark) and NDJSON, from a file object.
    csv = b"\xef\xbb\xbfrobot,task,state,approach,duration\r\npr2,pick,PICK,tele,30\r\n"
    assert c.import_file(io.BytesIO(csv))["accepted"] == 1
    nd = (json.dumps({"robot": "pr2", "task": "pick", "state": "PICK", "approach": "tele", "duration": 31}) + "\n").encode()
    assert c.import_file(io.BytesIO(nd))["accepted"] == 1
    assert c.table("pr2", "pick")["outcomes"] == 4
    c.delete_task("pr2", "pick")
    with pytest.raises(ProblemError) as e:
        c.task("pr2", "pick")
    assert e.value.status == 404 and e.value.code == "not_found"


def test_errors_carry_the_problem(daemon):
    c = Client(daemon.url)
    with pytest.raises(ProblemError) as e:
        c.report("pr2", "t", [{"state": "S", "approach": "a", "duration": -1}])
    assert e.value.status == 400
    assert e.value.errors[0]["pointer"] == "/outcomes/0/duration"
    assert e.value.problem["type"].startswith("urn:a3p:problem:")
    with pytest.raises(ProblemError) as e:
        c.import_file(io.BytesIO(b"robot,task,state,approach,duration\nr,t,S,a,-1\nr,t,S,a,x\n"))
    assert [x["pointer"] for x in e.value.errors] == ["/line/2/duration", "/line/3/duration"]


def test_an_unreachable_daemon_is_named():
    c = Client("http://127.0.0.1:1", retries=1, backoff=0.01)
    with pytest.raises(Unreachable) as e:
        c.table("pr2", "t")
    assert "http://127.0.0.1:1" in str(e.value)


def test_tokens_and_roles(make_daemon):
    d = make_daemon("--new-admin-token")
    admin = Client(d.url, token=d.token)
    made = admin.create_token("robot:pr2", "pr2-lab")
    assert made["token"].startswith("a3p_")
    robot = Client(d.url, token=made["token"])
    assert robot.report("pr2", "t", [{"state": "S", "approach": "a", "duration": 1.0}])["accepted"] == 1
    with pytest.raises(ProblemError) as e:
        robot.report("pr3", "t", [{"state": "S", "approach": "a", "duration": 1.0}])
    assert e.value.status == 403
    with pytest.raises(ProblemError) as e:
        Client(d.url, token="").table("pr2", "t")
    assert e.value.status == 401
    listed = admin.tokens()["tokens"]
    assert any(t["id"] == made["id"] for t in listed) and all("token" not in t for t in listed)
    admin.revoke_token(made["id"])
    with pytest.raises(ProblemError):
        robot.table("pr2", "t")


def test_a_backup_is_the_whole_database_for_admins(make_daemon, tmp_path):
    d = make_daemon("--new-admin-token")
    admin = Client(d.url, token=d.token)
    admin.report("pr2", "t", [{"state": "S", "approach": "a", "duration": 1.5}] * 3)
    b = admin.backup(tmp_path / "copy.db")
    assert b["steps"] == 3 and b["last_log_id"] == 3
    data = (tmp_path / "copy.db").read_bytes()
    assert data.startswith(b"SQLite format 3") and len(data) == b["bytes"]
    with pytest.raises(FileExistsError):
        admin.backup(tmp_path / "copy.db")
    reader = Client(d.url, token=admin.create_token("reader")["token"])
    with pytest.raises(ProblemError) as e:
        reader.backup(tmp_path / "refused.db")
    assert e.value.status == 403
    assert not list(tmp_path.glob("refused.db*"))


def test_https_with_the_daemons_certificate(make_daemon, tmp_path):
    cert, key = str(tmp_path / "cert.pem"), str(tmp_path / "key.pem")
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2",
                    "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1",
                    "-keyout", key, "-out", cert], check=True, capture_output=True)
    d = make_daemon("--tls-cert", cert, "--tls-key", key)
    assert d.url.startswith("https://")
    c = Client(d.url, ca_file=cert)
    assert c.report("pr2", "t", [{"state": "S", "approach": "a", "duration": 1.0}])["accepted"] == 1
    # Not trusting the certificate is no answer at all: it is never skipped.
    with pytest.raises(Unreachable) as e:
        Client(d.url, retries=0).table("pr2", "t")
    assert "CERTIFICATE_VERIFY_FAILED" in str(e.value) or "certificate" in str(e.value).lower()


def test_the_daemon_is_found_by_its_address_file_as_the_cli_finds_it(make_daemon, tmp_path, monkeypatch):
    address = tmp_path / "a3pd.url"
    d = make_daemon("--address-file", str(address))
    deadline = time.monotonic() + 10  # a3pd writes the file just after its "listening on" line
    while not address.exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    monkeypatch.delenv("A3P_SERVER", raising=False)
    monkeypatch.setenv("A3P_LISTEN", "0.0.0.0:1")  # the address file comes first
    monkeypatch.setenv("A3P_ADDRESS_FILE", str(address))
    c = Client()
    assert c.server == d.url
    assert c.ready()
    monkeypatch.delenv("A3P_ADDRESS_FILE")
    monkeypatch.setenv("A3P_LISTEN", f"0.0.0.0:{d.port}")
    assert Client().server == f"http://127.0.0.1:{d.port}"
    monkeypatch.setenv("A3P_SERVER", "http://127.0.0.2:9")
    assert Client().server == "http://127.0.0.2:9"
