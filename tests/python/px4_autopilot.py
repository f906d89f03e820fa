"""Plays a PX4 autopilot with pymavlink for tests/mavlink_pymavlink.rs.

Listens on udpin:127.0.0.1:PORT, sends HEARTBEAT (PX4, quadrotor) at 1 Hz and ATTITUDE and
HIGHRES_IMU at 50 Hz with fixed values (every other heartbeat as MAVLink 1), answers every
COMMAND_LONG with ACCEPTED, answers TIMESYNC requests with its time since boot in ns (the
time base of its ATTITUDE and HIGHRES_IMU) and sends its own at 1 Hz as PX4 does, and
records what the peer sends, decoded by pymavlink, as JSON (times are CLOCK_MONOTONIC
seconds, as time.monotonic gives them on Linux; "boot_ns" is its boot on that clock), and
the bytes of every message it received ("rx_raw") and sent ("tx_raw"; before the peer's
first datagram udpin has nowhere to send them), in order, as hex. Prints "ready" once
listening.
"""

import argparse
import json
import os
import sys
import time

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

ROLL, PITCH, YAW = 0.2, 0.1, 1.0  # NED/FRD, rad
ACC = (0.5, 0.25, -9.81)  # FRD specific force, m/s^2
GYRO = (0.1, 0.2, 0.3)  # FRD, rad/s


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--duration", type=float, required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    m = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{a.port}", source_system=1, source_component=1, dialect="common"
    )
    mav = mavutil.mavlink
    print("ready", flush=True)
    boot_ns = time.monotonic_ns()
    t0 = boot_ns * 1e-9
    end = t0 + a.duration
    next_hb = next_imu = next_sync = t0
    beats = 0
    rec = {"setpoints": [], "heartbeats": [], "commands": [], "other": {}, "boot_ns": boot_ns,
           "timesync_requests": [], "timesync_replies": [], "rx_raw": [], "tx_raw": []}
    m.mav.set_send_callback(lambda msg: rec["tx_raw"].append(msg.get_msgbuf().hex()))
    while time.monotonic() < end:
        now = time.monotonic()
        if now >= next_hb:
            next_hb += 1.0
            # Every other one as MAVLink 1, as an autopilot sends before it switches to 2.
            m.mav.heartbeat_send(
                mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4,
                mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 3 << 16, mav.MAV_STATE_ACTIVE,
                force_mavlink1=beats % 2 == 0,
            )
            beats += 1
        if now >= next_sync:
            next_sync += 1.0
            m.mav.timesync_send(0, time.monotonic_ns() - boot_ns)
        if now >= next_imu:
            next_imu += 0.02
            m.mav.attitude_send(int((now - t0) * 1e3), ROLL, PITCH, YAW, 0.0, 0.0, 0.0)
            m.mav.highres_imu_send(
                int((now - t0) * 1e6), *ACC, *GYRO, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0x3F
            )
        msg = m.recv_match(blocking=True, timeout=0.002)
        if msg is None:
            continue
        t = time.monotonic()
        kind = msg.get_type()
        if kind != "BAD_DATA":
            rec["rx_raw"].append(msg.get_msgbuf().hex())
        if kind == "SET_POSITION_TARGET_LOCAL_NED":
            rec["setpoints"].append([
                t, msg.coordinate_frame, msg.type_mask, msg.vx, msg.vy, msg.vz, msg.yaw_rate,
                msg.target_system, msg.target_component, msg.get_srcSystem(), msg.get_srcComponent(),
            ])
        elif kind == "HEARTBEAT":
            rec["heartbeats"].append([t, msg.type, msg.autopilot, msg.get_srcSystem(), msg.get_srcComponent()])
        elif kind == "COMMAND_LONG":
            rec["commands"].append([t, msg.command, msg.param1, msg.param2])
            m.mav.command_ack_send(msg.command, mav.MAV_RESULT_ACCEPTED)
        elif kind == "TIMESYNC" and msg.tc1 == 0:
            rec["timesync_requests"].append([t, msg.ts1])
            m.mav.timesync_send(time.monotonic_ns() - boot_ns, msg.ts1)
        elif kind == "TIMESYNC":
            # The companion's answer to ours: its clock, and our stamp echoed.
            rec["timesync_replies"].append([time.monotonic_ns(), msg.tc1, msg.ts1 + boot_ns])
        elif kind != "BAD_DATA":
            rec["other"][kind] = rec["other"].get(kind, 0) + 1
    with open(a.out, "w") as f:
        json.dump(rec, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
