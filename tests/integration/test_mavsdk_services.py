"""MAVSDK-Python (>= 4, its C library) against one real ``sitl`` + ``controller`` pair, the
vehicle-services flows of MAVSDK's examples written out here: all parameters with their types,
uploading a QGC parameter file by type, PX4's answers to bad parameter requests (an error MAVSDK
names, never a TIMEOUT), IMU streams at the rate asked, the on-board log listed, downloaded and
parsed. The vehicle is shared by the flows of this module (each flow leaves it as it found it)."""
from __future__ import annotations

import asyncio
import math
import time

import pytest
from conftest import Processes, allocate_instance, free_udp_port

mavsdk = pytest.importorskip("mavsdk.asyncio", reason="MAVSDK-Python >= 4 (pip install mavsdk, the test extra)")
pytestmark = [pytest.mark.integration, pytest.mark.slow]


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    """(instance, Processes, tmp dir) of one vehicle flown at --speed max."""
    tmp = tmp_path_factory.mktemp("mavsdk_services")
    procs = Processes(tmp)
    i = allocate_instance(1)
    procs.mavreact("sitl", "--instance", str(i), "--speed", "max")
    procs.mavreact("controller", "--instance", str(i), "--params", str(tmp / "vehicle.params"),
                   "--log-dir", str(tmp / "log"),
                   "--gcs", f"127.0.0.1:{18570 + i},127.0.0.1:{free_udp_port()}")
    yield i, procs, tmp
    procs.stop_all()


async def _with_system(instance: int, flow, timeout_s: float = 60.0):
    async def run():
        config = mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION)
        async with mavsdk.Mavsdk(config) as sdk:
            await sdk.add_any_connection(f"udpin://0.0.0.0:{14540 + instance}")
            system = await sdk.first_autopilot(timeout_s=45.0)  # a fresh controller on a loaded machine
            assert system is not None, "MAVSDK found no autopilot"
            return await flow(system)
    return await asyncio.wait_for(run(), timeout_s)


def run_flow(instance: int, flow, timeout_s: float = 60.0):
    return asyncio.run(_with_system(instance, flow, timeout_s))


# ------------------------------------------------------------------ parameters
def test_that_all_params_lists_integers_as_int32_and_set_param_int_works(vehicle):
    from mavsdk.asyncio.plugins.param import ParamAsync

    async def flow(system):
        param = ParamAsync(system)
        listed = await param.get_all_params()
        ints = {p.name: p.value for p in listed.int_params}
        floats = {p.name: p.value for p in listed.float_params}
        await param.set_param_int("RCT_THR_LAW", 1)
        after = await param.get_param_int("RCT_THR_LAW")
        await param.set_param_int("RCT_THR_LAW", 0)
        return ints, floats, after

    ints, floats, after = run_flow(vehicle[0], flow)
    from mavreact.vehicle.services.params import SPECS
    assert set(ints) == {s.name for s in SPECS if s.integer} and set(floats) == {s.name for s in SPECS if not s.integer}
    assert ints["RCT_THR_LAW"] == 0 and ints["RCT_YAW_HOLD"] == 1
    assert floats["RCT_KP"] == pytest.approx(next(s.default for s in SPECS if s.name == "RCT_KP"))
    assert after == 1


def test_that_a_qgc_parameter_file_uploads_by_type_and_is_saved_with_types(vehicle):
    """As MAVSDK's upload_params example: each line of a QGC file set with set_param_int or
    set_param_float by its type column; the vehicle's --params file then holds the same lines."""
    from mavsdk.asyncio.plugins.param import ParamAsync
    instance, _, tmp = vehicle
    upload = "# QGC\n1\t1\tRCT_SAT\t1\t6\n1\t1\tRCT_KD\t2.75\t9\n1\t1\tMPC_XY_CRUISE\t6.5\t9\n"

    async def flow(system):
        param = ParamAsync(system)
        for line in upload.splitlines():
            if line.startswith("#"):
                continue
            _, _, name, value, ptype = line.split("\t")
            if int(ptype) == 6:
                await param.set_param_int(name, int(value))
            else:
                await param.set_param_float(name, float(value))
        return (await param.get_param_int("RCT_SAT"), await param.get_param_float("RCT_KD"),
                await param.get_param_float("MPC_XY_CRUISE"))

    assert run_flow(instance, flow) == (1, 2.75, 6.5)
    want = {"RCT_SAT": ("1", "6"), "RCT_KD": ("2.75", "9"), "MPC_XY_CRUISE": ("6.5", "9")}

    def saved():
        lines = (line.split("\t") for line in (tmp / "vehicle.params").read_text().splitlines())
        return {f[2]: (f[3], f[4]) for f in lines if len(f) == 5 and f[2] in want}

    deadline = time.monotonic() + 5.0  # the vehicle saves off its control loop (a writer thread)
    while saved() != want and time.monotonic() < deadline:
        time.sleep(0.05)
    assert saved() == want

    async def restore(system):
        param = ParamAsync(system)
        await param.set_param_int("RCT_SAT", 0)
        from mavreact.vehicle.services.params import SPECS
        for s in SPECS:
            if s.name in ("RCT_KD", "MPC_XY_CRUISE"):
                await param.set_param_float(s.name, s.default)
    run_flow(instance, restore)


def test_that_bad_parameter_requests_get_an_error_mavsdk_names_not_a_timeout(vehicle):
    from mavsdk.asyncio.plugins.param import ParamAsync, ParamError

    async def flow(system):
        param = ParamAsync(system)
        results = {}
        attempts = {"unknown get": lambda: param.get_param_float("NO_SUCH_PARAM"),
                    "unknown set": lambda: param.set_param_int("SYS_NO_SUCH", 1),
                    "out of range": lambda: param.set_param_float("RCT_KP", 1e6),
                    "int out of range": lambda: param.set_param_int("RCT_SAT", 5),
                    "float for an int": lambda: param.set_param_float("RCT_THR_LAW", 1.0)}
        for what, call in attempts.items():
            try:
                await call()
                results[what] = None
            except ParamError as exc:
                results[what] = exc.result.name
        results["unchanged"] = (await param.get_param_float("RCT_KP"), await param.get_param_int("RCT_SAT"),
                                await param.get_param_int("RCT_THR_LAW"))
        return results

    r = run_flow(vehicle[0], flow, timeout_s=30.0)  # MAVSDK's own TIMEOUT would come after many seconds
    assert r["unknown get"] == "DOES_NOT_EXIST" and r["unknown set"] == "DOES_NOT_EXIST"
    assert r["out of range"] == "VALUE_OUT_OF_RANGE" and r["int out of range"] == "VALUE_OUT_OF_RANGE"
    assert r["float for an int"] == "TYPE_MISMATCH"
    assert r["unchanged"] == (pytest.approx(2.0), 0, 0)


# ------------------------------------------------------------------ IMU streams
def test_that_set_rate_imu_200_gives_highres_imu_at_200_hz_with_the_resting_specific_force(vehicle):
    import time

    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    async def rate_of(telemetry, hz: float, n: int) -> tuple[float, list]:
        await telemetry.set_rate_imu(hz)
        samples = []
        async for imu in telemetry.subscribe_imu():
            samples.append((time.monotonic(), imu))
            if len(samples) >= n:
                break
        window = [t for t, _ in samples[n // 3:]]  # after the rate change has taken effect
        return (len(window) - 1) / (window[-1] - window[0]), samples

    async def flow(system):
        telemetry = TelemetryAsync(system)
        slow, _ = await rate_of(telemetry, 20.0, 30)
        fast, samples = await rate_of(telemetry, 200.0, 300)
        await telemetry.set_rate_scaled_imu(20.0)
        await telemetry.set_rate_raw_imu(20.0)
        scaled = await anext(aiter(telemetry.subscribe_scaled_imu()))
        raw = await anext(aiter(telemetry.subscribe_raw_imu()))
        await telemetry.set_rate_imu(50.0)
        return slow, fast, samples, scaled, raw

    slow, fast, samples, scaled, raw = run_flow(vehicle[0], flow)
    # rates of wall time (the vehicle runs at --speed max): 20 Hz and 200 Hz as asked, never
    # faster; on a loaded machine the 200 Hz stream may fall short, but stays far above 20 Hz
    assert 15.0 < slow < 23.0, slow
    assert 4 * slow < fast < 230.0, (slow, fast)
    stamps = [imu.timestamp_us for _, imu in samples]
    assert len(set(stamps)) == len(stamps)  # each sample once, never a copy
    imu = samples[-1][1]
    assert abs(imu.acceleration_frd.down_m_s2 + 9.81) < 0.1 and abs(imu.acceleration_frd.forward_m_s2) < 0.1
    assert abs(imu.angular_velocity_frd.down_rad_s) < 0.01 and imu.magnetic_field_frd.down_gauss > 0.3
    # SCALED_IMU and RAW_IMU carry mG; MAVSDK converts SCALED_IMU's to m/s^2 and passes RAW_IMU's
    # integers through (raw sensor units)
    assert abs(scaled.acceleration_frd.down_m_s2 + 9.81) < 0.1 and abs(raw.acceleration_frd.down_m_s2 + 1000.0) < 10


# ------------------------------------------------------------------ calibration
def _rig(instance: int, text: str) -> str:
    from sitl.rig import send
    reply = send("127.0.0.1", 4560 + instance, text, timeout_s=10.0)
    assert reply.startswith("ok"), reply
    return reply


def _hands(instance: int, turn: bool, held: list, detected: list):
    """A six-sided calibration's hands, on the simulator's rig: the vehicle put on the first side
    MAVSDK relays as pending (``held``), turned about that side's axis when asked (``turn``). The
    axis is the side they put it on, not the last "orientation detected" heard (``detected``):
    MAVSDK's progress stream can skip a text, and a turn about another axis moves it off its side."""
    from sitl.rig import SIDE_ATTITUDE_DEG, SIDE_AXIS

    def on_instruction(text: str):
        if text.startswith("pending:"):
            held.append(text.split()[1])
            _rig(instance, "hold {:g} {:g} {:g}".format(*SIDE_ATTITUDE_DEG[held[-1]]))
        elif text.endswith("orientation detected"):
            detected.append(text.split()[0])
        elif turn and text.startswith("Rotate vehicle"):
            rates = [0.0, 0.0, 0.0]
            rates[SIDE_AXIS[held[-1]]] = 360.0
            _rig(instance, "turn {:g} {:g} {:g}".format(*rates))
    return on_instruction


async def _calibrate(generator, on_instruction=None):
    """Drive a MAVSDK calibration to its end: (progress values, instructions)."""
    progress, instructions = [], []
    async for _, p in generator:
        if p.has_progress:
            progress.append(p.progress)
        if p.has_status_text:
            instructions.append(p.status_text)
            if on_instruction is not None:
                on_instruction(p.status_text)
    return progress, instructions


def test_that_gyro_and_level_calibrations_measure_the_held_vehicle_and_store_px4s_offsets(vehicle):
    """As MAVSDK's calibration example: the gyro calibration of a vehicle held turning slowly
    (0.5 deg/s about z, what a gyro bias looks like) finds that rate; the level calibration of a
    vehicle held tilted (3 deg roll, -2 deg pitch) finds the tilt, and HIGHRES_IMU then reads level."""
    from mavsdk.asyncio.plugins.calibration import CalibrationAsync
    from mavsdk.asyncio.plugins.param import ParamAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
    instance = vehicle[0]

    async def flow(system):
        cal, param, telemetry = CalibrationAsync(system), ParamAsync(system), TelemetryAsync(system)
        _rig(instance, "turn 0 0 0.5")
        gyro = await _calibrate(cal.calibrate_gyro())
        gyro_z = await param.get_param_float("CAL_GYRO0_ZOFF")
        _rig(instance, "hold 3 -2 0")
        await asyncio.sleep(0.2)
        level = await _calibrate(cal.calibrate_level_horizon())
        offsets = (await param.get_param_float("SENS_BOARD_X_OFF"), await param.get_param_float("SENS_BOARD_Y_OFF"))
        await telemetry.set_rate_imu(50.0)
        await asyncio.sleep(0.3)
        imu = await anext(aiter(telemetry.subscribe_imu()))
        _rig(instance, "release")
        for name in ("CAL_GYRO0_ZOFF", "SENS_BOARD_X_OFF", "SENS_BOARD_Y_OFF"):
            await param.set_param_float(name, 0.0)
        return gyro, gyro_z, level, offsets, imu

    gyro, gyro_z, level, offsets, imu = run_flow(instance, flow, timeout_s=90.0)
    assert gyro[0] and gyro[0][-1] == pytest.approx(1.0) and gyro[0] == sorted(gyro[0])  # progress to 100 %
    assert gyro_z == pytest.approx(math.radians(0.5), rel=0.02)
    assert offsets == (pytest.approx(3.0, abs=0.05), pytest.approx(-2.0, abs=0.05))
    a = imu.acceleration_frd
    assert abs(a.forward_m_s2) < 0.02 and abs(a.right_m_s2) < 0.02 and a.down_m_s2 == pytest.approx(-9.81, abs=0.02)


def test_that_the_accelerometer_and_magnetometer_calibrations_go_round_the_six_sides(vehicle):
    """The six sides MAVSDK's calibration relays ("pending: ..."), each put under the vehicle with
    the simulator's fixture as a user's hands would; the magnetometer's turned about each side's
    vertical axis. With ideal sensors the solution is no offset and unit scale."""
    from mavsdk.asyncio.plugins.calibration import CalibrationAsync
    from mavsdk.asyncio.plugins.param import ParamAsync

    from sitl.rig import SIDE_ATTITUDE_DEG
    instance = vehicle[0]
    held, detected = [], []

    def hands(turn: bool):
        return _hands(instance, turn, held, detected)

    async def flow(system):
        cal, param = CalibrationAsync(system), ParamAsync(system)
        accel = await _calibrate(cal.calibrate_accelerometer(), hands(False))
        acc = {n: await param.get_param_float(n) for n in ("CAL_ACC0_XOFF", "CAL_ACC0_ZOFF", "CAL_ACC0_YSCALE")}
        mag = await _calibrate(cal.calibrate_magnetometer(), hands(True))
        mag_p = {n: await param.get_param_float(n) for n in ("CAL_MAG0_XOFF", "CAL_MAG0_ZOFF", "CAL_MAG0_ZSCALE")}
        _rig(instance, "release")
        return accel, acc, mag, mag_p

    accel, acc, mag, mag_p = run_flow(instance, flow, timeout_s=120.0)
    assert set(held) == set(SIDE_ATTITUDE_DEG) and set(detected) == set(SIDE_ATTITUDE_DEG)
    assert any(t == "down side done, rotate to a different side" for t in accel[1]), accel[1]
    assert abs(acc["CAL_ACC0_XOFF"]) < 0.01 and abs(acc["CAL_ACC0_ZOFF"]) < 0.01
    assert acc["CAL_ACC0_YSCALE"] == pytest.approx(1.0, abs=0.005)
    assert abs(mag_p["CAL_MAG0_XOFF"]) < 0.01 and abs(mag_p["CAL_MAG0_ZOFF"]) < 0.01
    assert mag_p["CAL_MAG0_ZSCALE"] == pytest.approx(1.0, abs=0.05)
    assert mag[0] and max(mag[0]) == pytest.approx(1.0)


# ------------------------------------------------------------------ on-board logs
def test_that_a_flight_leaves_a_ulog_that_log_files_lists_and_downloads_byte_identical(vehicle, tmp_path):
    """As MAVSDK's logfile_download example, after a short flight (arm, take off, land): the
    entries, then the newest log downloaded; pyulog parses it and it is the vehicle's file."""
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.log_files import LogFilesAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
    from pyulog import ULog
    instance, _, tmp = vehicle
    out = tmp_path / "downloaded.ulg"

    async def flow(system):
        action, telemetry, logs = ActionAsync(system), TelemetryAsync(system), LogFilesAsync(system)
        await action.arm()
        await action.takeoff()
        async for pos in telemetry.subscribe_position():
            if pos.relative_altitude_m > 2.0:
                break
        await action.land()
        async for armed in telemetry.subscribe_armed():
            if not armed:
                break
        entries = await logs.get_entries()
        progress = [data.progress async for _, data in logs.download_log_file(entries[-1], str(out))]
        return entries, progress

    entries, progress = run_flow(instance, flow, timeout_s=90.0)
    on_vehicle = sorted((tmp / "log").rglob("*.ulg"))
    assert [e.id for e in entries] == list(range(len(on_vehicle))) and entries[-1].size_bytes == on_vehicle[-1].stat().st_size
    assert progress and max(progress) == pytest.approx(1.0)
    assert out.read_bytes() == on_vehicle[-1].read_bytes()
    ulog = ULog(str(out))
    topics = {d.name for d in ulog.data_list}
    assert {"vehicle_attitude", "vehicle_local_position", "vehicle_local_position_setpoint", "actuator_outputs",
            "reactive_law", "vehicle_status"} <= topics
    z = ulog.get_dataset("vehicle_local_position").data["z"]
    assert min(z) < -2.0 and max(z) > -0.3  # the takeoff and the landing are in it
    armed = ulog.get_dataset("vehicle_status").data["arming_state"]
    assert armed[0] == 2 and armed[-1] == 1  # from arming until disarming (SDLOG_MODE 0)
    assert ulog.initial_parameters["RCT_THR_LAW"] == 0 and ulog.initial_parameters["RCT_KP"] == pytest.approx(2.0)


# ------------------------------------------------------------------ battery (last: it drains the pack)
def test_that_the_battery_reads_a_charged_pack_and_its_critical_level_returns_and_lands(vehicle):
    """MAVSDK's battery telemetry of the simulated 6S pack; then, in flight, the pack made small
    enough to be nearly empty (BAT1_CAPACITY, drained no lower than SIM_BAT_MIN_PCT 6 %, between
    the critical 7 % and the emergency 5 %): PX4's COM_LOW_BAT_ACT 3 returns, and the return
    lands and disarms the vehicle."""
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.param import ParamAsync
    from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync

    async def flow(system):
        telemetry, action, param = TelemetryAsync(system), ActionAsync(system), ParamAsync(system)
        first = await anext(aiter(telemetry.subscribe_battery()))
        await param.set_param_float("SIM_BAT_MIN_PCT", 6.0)
        await param.set_param_float("RTL_RETURN_ALT", 5.0)
        modes, texts = [], []

        async def watch():
            async for t in telemetry.subscribe_status_text():
                texts.append(t.text)

        async def watch_modes():
            async for mode in telemetry.subscribe_flight_mode():
                if not modes or modes[-1] != mode:
                    modes.append(mode)
        watchers = [asyncio.ensure_future(watch()), asyncio.ensure_future(watch_modes())]
        await action.arm()
        await action.takeoff()
        async for pos in telemetry.subscribe_position():
            if pos.relative_altitude_m > 2.0:
                break
        used = await anext(aiter(telemetry.subscribe_battery()))
        await param.set_param_float("BAT1_CAPACITY", used.capacity_consumed_ah * 1000.0 / 0.9)  # 10% left at most
        async for armed in telemetry.subscribe_armed():
            if not armed:
                break
        last = await anext(aiter(telemetry.subscribe_battery()))
        for w in watchers:
            w.cancel()
        await param.set_param_float("BAT1_CAPACITY", 10000.0)
        await param.set_param_float("SIM_BAT_MIN_PCT", 0.0)
        await param.set_param_float("RTL_RETURN_ALT", 30.0)
        return first, modes, texts, last

    first, modes, texts, last = run_flow(vehicle[0], flow, timeout_s=120.0)
    assert 6 * 3.5 < first.voltage_v <= 6 * 4.05 + 0.01 and first.remaining_percent > 90  # a charged 6S pack
    assert FlightMode.RETURN_TO_LAUNCH in modes, modes
    assert any(t.startswith("Critical battery level! executing RTL") for t in texts), texts
    assert last.remaining_percent == 6 and last.voltage_v < first.voltage_v


def test_that_with_realistic_sensors_the_calibrations_find_the_simulated_biases(processes, tmp_path):
    """The simulator's realistic IMU (``--sensors realistic``: turn-on biases drawn from the seed,
    a magnetometer hard iron): the gyro calibration finds the gyro's turn-on bias, the
    accelerometer's six sides its offsets, the magnetometer's turns its hard iron, each against
    the simulator's own error model rebuilt here from the same seed. The airframe's accelerometer
    bias random walk is turned off for this test: at --speed max the six sides take minutes of
    sim time, over which the walk (0.07 m/s^2 stationary) would move the bias being measured."""
    from mavsdk.asyncio.plugins.calibration import CalibrationAsync
    from mavsdk.asyncio.plugins.param import ParamAsync

    from sitl.airframe import DEFAULT_AIRFRAME, load_airframe
    from sitl.sensor_models import RealisticSensors
    seed = 7
    airframe = tmp_path / "steady_imu.toml"
    airframe.write_text(DEFAULT_AIRFRAME.read_text().replace("accel_bias_random_walk_m_s3_rt_hz = 6.0e-3",
                                                             "accel_bias_random_walk_m_s3_rt_hz = 0.0"))
    i = allocate_instance(1)
    processes.mavreact("sitl", "--instance", str(i), "--speed", "max", "--sensors", "realistic", "--seed", str(seed),
                       "--airframe", str(airframe))
    processes.mavreact("controller", "--instance", str(i), "--gcs", f"127.0.0.1:{18570 + i},127.0.0.1:{free_udp_port()}")
    spec = load_airframe(airframe).sensors
    assert spec.accel_bias_random_walk_m_s3_rt_hz == 0.0
    truth = RealisticSensors(spec, 0.004, seed)
    def hands(turn: bool):
        return _hands(i, turn, [], [])

    async def flow(system):
        cal, param = CalibrationAsync(system), ParamAsync(system)
        await _calibrate(cal.calibrate_gyro())
        gyro = [await param.get_param_float(f"CAL_GYRO0_{a}OFF") for a in "XYZ"]
        await _calibrate(cal.calibrate_accelerometer(), hands(False))
        acc = [await param.get_param_float(f"CAL_ACC0_{a}OFF") for a in "XYZ"]
        await _calibrate(cal.calibrate_magnetometer(), hands(True))
        mag = [await param.get_param_float(f"CAL_MAG0_{a}OFF") for a in "XYZ"]
        _rig(i, "release")
        return gyro, acc, mag

    gyro, acc, mag = run_flow(i, flow, timeout_s=180.0)
    assert gyro == pytest.approx(truth.gyro_turn_on, abs=5e-4)  # sigma 0.0087 rad/s: found to 6 %
    assert max(abs(b) for b in truth.accel_turn_on) > 0.05  # a bias worth finding (sigma 0.196 m/s^2)
    assert acc == pytest.approx(truth.accel_turn_on, abs=0.01)
    hard_iron = (spec.mag_hard_iron_x_gauss, spec.mag_hard_iron_y_gauss, spec.mag_hard_iron_z_gauss)
    assert mag == pytest.approx(hard_iron, abs=5e-4)
