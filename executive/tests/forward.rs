//! The forward guard in the running executive: a scan whose ψd says the
//! tunnel lies behind never turns the UAV round. Lock-step over a
//! process-local bus, on the truth estimator, so the ψd each scan carries is
//! exactly what the guard judges.

mod common;

use common::*;
use iceoryx2::prelude::*;
use tunnel_executive::Executive;
use tunnel_executive::config::Config;
use tunnel_ipc::*;

/// Flies 60 scans on the axis, then `scans` scans whose ψd is `psi_d_rad`;
/// returns the last command.
fn fly(config: Config, prefix: &str, psi_d_rad: f32, scans: usize) -> CommandSample {
    let bus = Bus::<local::Service>::open("exec", prefix).unwrap();
    let mut exec = Executive::new(config, &bus).unwrap();
    let mut plant = FakePlant::new(&bus);
    for _ in 0..60 {
        plant.publish(offset_scan(), 0.0);
        exec.step_data_triggered();
    }
    assert_eq!(plant.newest_command().unwrap().mode(), Some(Mode::Nominal));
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
