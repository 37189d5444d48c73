"""The secure example of mavreact/bus/examples works as documented: TLS with client
certificates, user/password, and an access-control rule letting only the ground station
publish on ``*/*/mav/in``. The certificates come from the example's own make-certs.sh."""
from __future__ import annotations

import shutil
import subprocess
import time
from pathlib import Path

import pytest
from bus_helpers import answered_list, encoder, heartbeat_frame, parse_frames, start_router, wait_until
from pymavlink.dialects.v20 import common as mavlink2

from mavreact.bus.ground_link import GroundLink
from mavreact.bus.keys import in_key
from mavreact.bus.session import Mode, bus_session, open_session
from mavreact.bus.vehicle_bus import VehicleBus
from mavreact.errors import UserError

pytestmark = [pytest.mark.integration,
              pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command")]

EXAMPLES = Path(__file__).resolve().parents[2] / "mavreact" / "bus" / "examples"


@pytest.fixture
def secure_router(processes, tmp_path, monkeypatch):
    """The example router (TLS + mTLS + user/password + ACL) on a free port, run from a
    directory holding the example files and freshly made certificates; the test's working
    directory is the same, so the examples' relative paths resolve."""
    for f in EXAMPLES.iterdir():
        if f.suffix in (".json5", ".txt", ".sh"):
            shutil.copy(f, tmp_path / f.name)
    subprocess.run(["sh", "make-certs.sh", "certs"], cwd=tmp_path, check=True, capture_output=True, timeout=60)
    monkeypatch.chdir(tmp_path)
    endpoint, _ = start_router(processes, "--config", "router-secure.json5", cwd=tmp_path, scheme="tls")
    return endpoint


def write_config(name: str, body: str) -> str:
    Path(name).write_text(body)
    return name


CA = 'root_ca_certificate: "certs/ca.pem"'
GCS_CERT = 'enable_mtls: true, connect_certificate: "certs/gcs.pem", connect_private_key: "certs/gcs-key.pem"'
GCS_PASSWORD = 'auth: { usrpwd: { user: "gcs", password: "gcs-secret-change-me" } }'


@pytest.mark.parametrize("case, body", [
    ("nothing", None),
    ("no client certificate", f"{{ transport: {{ link: {{ tls: {{ {CA} }} }}, {GCS_PASSWORD} }} }}"),
    ("no password", f"{{ transport: {{ link: {{ tls: {{ {CA}, {GCS_CERT} }} }} }} }}"),
    ("wrong password", f'{{ transport: {{ link: {{ tls: {{ {CA}, {GCS_CERT} }} }}, '
                       f'auth: {{ usrpwd: {{ user: "gcs", password: "guess" }} }} }} }}'),
])
def test_that_a_client_without_credentials_cannot_connect(secure_router, case, body):
    config = write_config("client.json5", body) if body else None
    with pytest.raises(UserError, match="cannot reach a zenoh router"):
        open_session(Mode.CLIENT, connect=[secure_router], config_file=config).close()
    # The same router takes the ground station's full credentials (the example file).
    with bus_session(Mode.CLIENT, connect=[secure_router], config_file="gcs.json5") as session:
        assert not session.is_closed()


def test_that_plain_tcp_is_refused_by_the_tls_router(secure_router):
    with pytest.raises(UserError, match="cannot reach a zenoh router"):
        open_session(Mode.CLIENT, connect=[secure_router.replace("tls/", "tcp/")], config_file="gcs.json5").close()


def test_that_a_vehicle_identity_cannot_command_another_vehicle(secure_router):
    command = mavlink2.MAVLink_command_long_message(1, 1, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    with VehicleBus.connect(sysid=1, endpoint=secure_router, config_file="vehicle-1.json5") as vehicle1, \
            VehicleBus.connect(sysid=2, endpoint=secure_router, config_file="vehicle-2.json5") as vehicle2, \
            bus_session(Mode.CLIENT, connect=[secure_router], config_file="vehicle-2.json5") as rogue, \
            GroundLink.connect(sysid=1, endpoint=secure_router, config_file="gcs.json5") as gcs:
        # Under the ACL vehicles still publish telemetry and liveliness the ground station sees.
        assert wait_until(lambda: answered_list(gcs.session) == [1, 2])
        hb = None
        for _ in range(100):
            vehicle1.send(heartbeat_frame(encoder(1, 1)), "HEARTBEAT")
            hb = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=0.05)
            if hb:
                break
        assert hb is not None and hb.get_srcSystem() == 1

        # Vehicle 2's identity publishes an arm command on vehicle 1's mav/in: the router drops it.
        rogue_frame = bytes(command.pack(encoder(2, 1)))
        for _ in range(5):
            rogue.put(in_key("mavreact", 1), rogue_frame)
        # The ground station's identity, same key, afterwards: delivered.
        gcs.mav.send(command)
        frames = wait_until(vehicle1.drain)
        time.sleep(0.3)
        frames += vehicle1.drain()
        assert rogue_frame not in frames
        assert [(m.get_type(), m.get_srcSystem()) for m in parse_frames(frames)] == [("COMMAND_LONG", 255)]
        assert vehicle2.drain() == []
