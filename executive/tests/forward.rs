//! The forward guard in the running executive: a scan whose ψd says the
//! tunnel lies behind never turns the UAV round. Lock-step over a
//! process-local bus, on the truth estimator, so the ψd each scan carries is
//! exactly what the guard judges.

mod common;

use common::*;
use tunnel_executive::config::Config;
use tunnel_ipc::*;

/// Flies 60 scans on the axis, then `scans` scans whose ψd is `psi_d_rad`;
/// returns the last command.
fn fly(config: Config, prefix: &str, psi_d_rad: f32, scans: usize) -> CommandSample {
    let (_bus, mut exec, mut plant) = flying_nominal(config, prefix);
    for _ in 0..scans {
        plant.publish(offset_scan(), psi_d_rad);
        exec.step_data_triggered();
    }
    plant.newest_command().unwrap()
}

#[test]
fn a_scan_saying_the_tunnel_lies_behind_is_held_and_never_turns_the_uav_round() {
    // 3 s of scans with the axis 172° to the right of the nose (a chamber's
    // far wall, a pocket behind): the UAV keeps its heading of travel.
    let p = prefix("forward-held");
    let c = fly(truth_config(&p), &p, 3.0, 180);
    assert_eq!(c.mode(), Some(Mode::Degraded), "reason {}", c.reason());
    assert!(
        Reason(c.reason).contains(Reason::HEADING_HELD),
        "{}",
        c.reason()
    );
    assert!(
        c.yaw_rate_radps.abs() < 0.05,
        "yaw rate {}",
        c.yaw_rate_radps
    );
    assert!(c.vx_mps > 0.5, "still flying forward: {}", c.vx_mps);
}

#[test]
fn without_the_guard_the_same_scans_turn_the_uav_at_full_rate() {
    let p = prefix("forward-off");
    let mut config = truth_config(&p);
    config.forward.enabled = false;
    let c = fly(config, &p, 3.0, 30);
    assert!(c.yaw_rate_radps < -2.0, "yaw rate {}", c.yaw_rate_radps);
    assert!(!Reason(c.reason).contains(Reason::HEADING_HELD));
}

/// Flies 60 scans on the axis, publishes `bad` (its seq set) between two
/// scans' IMU samples, then flies 300 more; returns every later command.
fn fly_past_one_imu_sample(prefix: &str, mut bad: ImuSample) -> Vec<CommandSample> {
    let (_bus, mut exec, mut plant) = flying_nominal(truth_config(prefix), prefix);
    plant.imu_seq += 1;
    bad.seq = plant.imu_seq;
    plant.imu.send_copy(bad).unwrap();
    (0..300)
        .map(|_| {
            plant.publish(offset_scan(), 0.0);
            exec.step_data_triggered();
            plant.newest_command().unwrap()
        })
        .collect()
}

/// A level IMU sample at rest.
fn level(stamp_ns: u64) -> ImuSample {
    let mut s = ImuSample::zeroed();
    (s.stamp_ns, s.accel_mps2) = (stamp_ns, [0.0, 0.0, 9.806_65]);
    s
}

#[test]
fn one_impossible_imu_sample_neither_turns_the_uav_nor_hovers_it_for_good() {
    // 4 ms at 600 rad/s (a bit flip) would turn the gyro's heading by 2.4 rad.
    let p = prefix("imu-rate");
    let mut spin = level(1_000_000_000 + 60 * 16_666_667 + 4_000_000);
    spin.gyro_radps = [0.0, 0.0, 600.0];
    for (k, c) in fly_past_one_imu_sample(&p, spin).iter().enumerate() {
        assert_eq!(c.mode(), Some(Mode::Nominal), "scan {k}: {}", c.reason());
        assert!(c.yaw_rate_radps.abs() < 0.2, "scan {k}: {c:?}");
    }
    // A stamp from the far future: refused, and the IMU's next samples are taken.
    let p = prefix("imu-future");
    let last = fly_past_one_imu_sample(&p, level(u64::MAX - 1));
    let c = last.last().unwrap();
    assert_eq!(c.mode(), Some(Mode::Nominal), "{}", c.reason());
}

#[test]
fn no_single_bit_upset_of_an_imu_sample_outlives_it() {
    // Every bit of a good sample (4 ms after the last, turning at 0.1 rad/s) flipped in
    // turn: whatever the flip made of it, 5 s later the UAV flies on along the axis.
    let mut good = level(1_000_000_000 + 60 * 16_666_667 + 4_000_000);
    good.gyro_radps = [0.0, 0.0, 0.1];
    let bits = 8 * core::mem::size_of::<ImuSample>();
    for bit in 0..bits {
        let mut flipped = good;
        // SAFETY: ImuSample is repr(C) integers and floats (`Zeroed`): any bytes are one.
        let bytes = unsafe {
            core::slice::from_raw_parts_mut(
                (&mut flipped as *mut ImuSample).cast::<u8>(),
                core::mem::size_of::<ImuSample>(),
            )
        };
        bytes[bit / 8] ^= 1 << (bit % 8);
        let p = prefix(&format!("imu-bit-{bit}"));
        let after = fly_past_one_imu_sample(&p, flipped);
        for c in &after[after.len() - 60..] {
            assert_eq!(c.mode(), Some(Mode::Nominal), "bit {bit}: {}", c.reason());
            assert!(c.yaw_rate_radps.abs() < 0.2, "bit {bit}: {c:?}");
        }
    }
}
