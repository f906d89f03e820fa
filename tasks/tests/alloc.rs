//! Zero heap allocations on the frame path: a counting global allocator
//! watches 1000 frames of the whole chain (attitude → fusion → raster →
//! section → simplify → polylabel → control), everything built beforehand.

use tunnel_ipc::ImuSample;
use tunnel_tasks::attitude::{AttitudeConfig, AttitudeFilter};
use tunnel_tasks::chain::{Chain, ChainConfig};
use tunnel_tasks::synthetic::SyntheticTunnel;

use tunnel_test_support::{CountingAllocator, assert_counting, count_allocations};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn thousand_frames_of_the_chain_allocate_nothing() {
    assert_counting();
    // Varied scans (circle and horseshoe, off-axis, tilted, yawed, noisy),
    // plus one with a NaN-laden LiDAR so the error paths run too.
    let mut scans = Vec::new();
    for k in 0..8u64 {
        let t = k as f64;
        let base = if k % 2 == 0 {
            SyntheticTunnel::circle(2.0 + 0.3 * t)
        } else {
            SyntheticTunnel::horseshoe(2.5, 1.4)
        };
        scans.push(
            base.with_offset(0.1 * t - 0.4, 0.05 * t - 0.2)
                .with_attitude(0.05 * t - 0.2, 0.03 * t - 0.1, 0.1 - 0.02 * t)
                .with_noise(0.01, k + 1)
                .scan(),
        );
    }
    let mut broken = scans[0];
    broken.top.ranges_m.iter_mut().for_each(|r| *r = f32::NAN);
    broken
        .bottom
        .ranges_m
        .iter_mut()
        .for_each(|r| *r = f32::NAN);
    scans.push(broken);
    let imu = ImuSample {
        seq: 0,
        stamp_ns: 0,
        gyro_radps: [0.01, -0.02, 0.0],
        accel_mps2: [0.1, 0.2, 9.8],
        inclinometer_rad: [0.0; 2],
        inclinometer_valid: 0,
        _pad: [0; 7],
    };
    let mut attitude = AttitudeFilter::new(AttitudeConfig::default());
    let mut chain = Box::new(Chain::new(&scans[0], ChainConfig::default()).unwrap());
    let (mut ok, mut failed) = (0usize, 0usize);

    let ((), allocations) = count_allocations(|| {
        for frame in 0..1000u64 {
            let sample = ImuSample {
                seq: frame,
                stamp_ns: frame * 16_666_667,
                ..imu
            };
            let est = attitude.update(&sample);
            let scan = &scans[(frame as usize) % scans.len()];
            let psi_d = 0.05 * ((frame % 7) as f32 - 3.0);
            match chain.step(scan, est.roll_rad, est.pitch_rad, psi_d, 1.0 / 60.0) {
                Ok(_) => ok += 1,
                Err(_) => failed += 1,
            }
        }
    });

    assert_eq!(
        allocations.thread, 0,
        "heap allocations on the frame path (this thread)"
    );
    assert_eq!(ok + failed, 1000);
    assert!(ok >= 800 && failed >= 100, "ok {ok}, failed {failed}");
}
