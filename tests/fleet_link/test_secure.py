"""The fleet link on a broker that wants a user and password (``mosquitto_passwd``) and speaks
TLS (a throw-away CA and server certificate made here with the system's ``openssl``): the
probe's verdicts, a wrong password as one line and exit 2 from both commands, and a whole
shift over ``mqtts://`` with a password."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from tests.conftest import one_line_error, run_cli
from tests.fleet_link.conftest import MOSQUITTO, Broker, free_port, start_sim, stop
from tests.fleet_link.test_e2e import _wait_finished
from tests.service.conftest import small_instance, start_server

from beamroute.fleet_link.bus import probe
from beamroute.fleet_link.record import Recorder, check_wire
from beamroute.fleet_link.wire import BrokerUrl

OPENSSL = shutil.which("openssl")
PASSWD = shutil.which("mosquitto_passwd")
USER, PASSWORD = "fleet", "s3cret word"


@dataclass
class Secure:
    broker: Broker
    tls_port: int
    ca: Path
    right: Path  # the password file of the right password
    wrong: Path

    def plain(self, password: str | None = PASSWORD) -> BrokerUrl:
        return BrokerUrl("127.0.0.1", self.broker.port, False, USER if password else None, password)

    def tls(self, password: str | None = PASSWORD) -> BrokerUrl:
        return BrokerUrl("127.0.0.1", self.tls_port, True, USER if password else None, password)


def _certificates(tmp: Path) -> Path:
    """A CA and a server certificate for 127.0.0.1 signed by it (strict X.509: the CA's
    constraints critical, key identifiers, the address as a subjectAltName)."""
    assert OPENSSL is not None

    def run(*args: str) -> None:
        subprocess.run([OPENSSL, *args], cwd=tmp, check=True, capture_output=True)

    (tmp / "ca.ext").write_text(
        "basicConstraints=critical,CA:TRUE\nkeyUsage=critical,keyCertSign,cRLSign\nsubjectKeyIdentifier=hash\n"
    )
    (tmp / "server.ext").write_text(
        "basicConstraints=critical,CA:FALSE\nkeyUsage=critical,digitalSignature,"
        "keyEncipherment\nextendedKeyUsage=serverAuth\nsubjectAltName=IP:127.0.0.1\n"
        "subjectKeyIdentifier=hash\nauthorityKeyIdentifier=keyid\n"
    )
    run(
        "req",
        "-new",
        "-newkey",
        "rsa:2048",
        "-nodes",
        "-keyout",
        "ca.key",
        "-out",
        "ca.csr",
        "-subj",
        "/CN=beamroute test CA",
    )
    run("x509", "-req", "-in", "ca.csr", "-signkey", "ca.key", "-out", "ca.crt", "-days", "2", "-extfile", "ca.ext")
    run(
        "req",
        "-new",
        "-newkey",
        "rsa:2048",
        "-nodes",
        "-keyout",
        "server.key",
        "-out",
        "server.csr",
        "-subj",
        "/CN=127.0.0.1",
    )
    run(
        "x509",
        "-req",
        "-in",
        "server.csr",
        "-CA",
        "ca.crt",
        "-CAkey",
        "ca.key",
        "-CAcreateserial",
        "-out",
        "server.crt",
        "-days",
        "2",
        "-extfile",
        "server.ext",
    )
    return tmp / "ca.crt"


@pytest.fixture(scope="module")
def secure(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Secure]:
    if MOSQUITTO is None or PASSWD is None:
        pytest.skip("mosquitto and mosquitto_passwd are not installed (apt-get install mosquitto)")
    if OPENSSL is None:
        pytest.skip(
            "openssl is not installed (the cryptography package is not in the lock either): "
            "the TLS tests need one of them to make a throw-away CA"
        )
    tmp = tmp_path_factory.mktemp("secure")
    ca = _certificates(tmp)
    passwd = tmp / "passwd"
    subprocess.run([PASSWD, "-b", "-c", str(passwd), USER, PASSWORD], check=True, capture_output=True)
    passwd.chmod(0o600)
    port, tls_port = free_port(), free_port()
    conf = tmp / "mosquitto.conf"
    # run as root, mosquitto drops to its own user, who cannot read pytest's private temp dir
    user = "user root\n" if os.geteuid() == 0 else ""
    conf.write_text(
        f"{user}per_listener_settings false\nallow_anonymous false\npassword_file {passwd}\n"
        f"persistence false\nlistener {port} 127.0.0.1\nlistener {tls_port} 127.0.0.1\n"
        f"cafile {ca}\ncertfile {tmp / 'server.crt'}\nkeyfile {tmp / 'server.key'}\n"
    )
    right, wrong = tmp / "right.txt", tmp / "wrong.txt"
    right.write_text(PASSWORD + "\n")
    wrong.write_text("not the password\n")
    b = Broker(port, conf)
    b.start()
    yield Secure(b, tls_port, ca, right, wrong)
    b.stop()


@pytest.mark.slow  # a broker of its own
def test_probe_tells_refusals_from_a_broker_not_there(secure: Secure):
    ca = str(secure.ca)
    assert probe(secure.plain()) == ("ok", "")
    assert probe(secure.tls(), ca) == ("ok", "")
    kind, why = probe(secure.plain("wrong"))
    assert kind == "refused" and "refused" in why
    assert probe(secure.plain(None))[0] == "refused"  # no anonymous users
    kind, why = probe(secure.tls(), None)  # the system's CAs do not know ours
    assert kind == "refused" and "not trusted" in why
    kind, why = probe(BrokerUrl("127.0.0.1", secure.broker.port, True, USER, PASSWORD), ca)  # TLS on a plain port
    assert kind == "refused" and "TLS" in why
    kind, why = probe(BrokerUrl("127.0.0.1", secure.tls_port, False, USER, PASSWORD), timeout_s=2.0)
    assert kind == "unreachable" and "mqtts://" in why
    assert probe(BrokerUrl("127.0.0.1", free_port()))[0] == "unreachable"


@pytest.mark.slow
def test_a_wrong_password_is_one_line_and_exit_2(secure: Secure, tmp_path: Path, capsys: pytest.CaptureFixture):
    inst = tmp_path / "inst.json"
    inst.write_text(json.dumps(small_instance(4, 1, 1)))
    url = f"mqtts://127.0.0.1:{secure.tls_port}"
    code, _, err = run_cli(
        [
            "serve",
            "--db",
            str(tmp_path / "x.sqlite"),
            "--mqtt",
            url,
            "--mqtt-username",
            USER,
            "--mqtt-password-file",
            str(secure.wrong),
            "--mqtt-ca-file",
            str(secure.ca),
        ],
        capsys,
    )
    one_line_error(code, err, "--mqtt", "refused")
    code, _, err = run_cli(
        [
            "serve",
            "--db",
            str(tmp_path / "x.sqlite"),
            "--mqtt",
            url,
            "--mqtt-username",
            USER,
            "--mqtt-password-file",
            str(secure.right),
        ],
        capsys,
    )  # no CA: not trusted
    one_line_error(code, err, "--mqtt", "not trusted")
    code, _, err = run_cli(
        [
            "fleet-sim",
            "--mqtt",
            f"mqtt://{USER}:nope@127.0.0.1:{secure.broker.port}",
            "--manufacturer",
            "M",
            "--serials",
            "a",
            "--instance",
            str(inst),
        ],
        capsys,
    )
    one_line_error(code, err, "--mqtt", "refused", "***")
    assert "nope" not in err  # the password is not printed


@pytest.mark.slow
def test_a_shift_over_tls_with_a_password(secure: Secure, tmp_path: Path):
    """serve and fleet-sim on the TLS listener with user and password: every task served once,
    the wire valid (a recorder with the same credentials)."""
    inst = small_instance(6, 2, 2)
    path = tmp_path / "inst.json"
    path.write_text(json.dumps(inst))
    url = f"mqtts://127.0.0.1:{secure.tls_port}"
    srv = start_server(
        tmp_path,
        token=None,
        extra=(
            "--mqtt",
            url,
            "--mqtt-username",
            USER,
            "--mqtt-password-file",
            str(secure.right),
            "--mqtt-ca-file",
            str(secure.ca),
        ),
    )
    sim, _ = start_sim(
        tmp_path,
        secure.broker,
        ["a", "b"],
        path,
        20.0,
        "--username",
        USER,
        "--password-file",
        str(secure.right),
        "--ca-file",
        str(secure.ca),
        url=url,
    )
    rec = Recorder(secure.tls(), "M", ca_file=str(secure.ca)).start()
    try:
        with srv.client() as c:
            r = c.post(
                "/v1/plans",
                json={
                    "instance": inst,
                    "scheme": "ca",
                    "solver": "heuristic",
                    "time_limit_s": 0.5,
                    "fleet": {"manufacturer": "M", "serials": ["a", "b"]},
                },
            )
            assert r.status_code == 202, r.text
            plan_id = r.json()["id"]
            got = _wait_finished(c, plan_id, 40)
    finally:
        wire = rec.stop()
        stop(sim)
        srv.kill()
    assert {int(k) for k in got["fleet"]["served"]} == set(range(1, 7))
    report = check_wire(wire, 6, [])
    assert report.ok and len(report.served) == 6, report.summary()
    assert {t.split("/")[-1] for _, t, _ in wire} >= {"order", "state", "connection"}
