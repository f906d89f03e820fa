//! A process-local bench for executive tests: publishes synthetic scans, IMU
//! samples and truth on a `local::Service` bus and reads the commands back.

#![allow(dead_code)]

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use tunnel_executive::config::{Config, Estimator, ReleaseMode};
use tunnel_ipc::*;
use tunnel_models::YawNet;
use tunnel_models::weights::load_weights;
use tunnel_tasks::synthetic::SyntheticTunnel;

/// A unique prefix per test (tests of one binary run in parallel threads and
/// local services are shared by the whole process).
pub fn prefix(test: &str) -> String {
    format!("exec-test/{}/{test}", std::process::id())
}

/// Lock-step configuration flying on ground truth (no CNN weights needed).
pub fn truth_config(prefix: &str) -> Config {
    let mut c = Config::default();
    c.frame.release = ReleaseMode::Data;
    c.estimator.primary = Estimator::Truth;
    c.estimator.cross_check = false;
    c.ipc.prefix = prefix.to_string();
    c
}

/// What flies: the CNN with the shipped weights (the configuration's
/// default), cross-checked by the geometric estimator, released as `release`.
pub fn flying_config(prefix: &str, release: ReleaseMode) -> Config {
    let mut c = Config::default();
    assert_eq!(
        (c.estimator.primary, c.estimator.cross_check),
        (Estimator::Cnn, true)
    );
    assert!(
        c.estimator
            .weights
            .ends_with("models/weights/yaw_cnn.safetensors")
    );
    assert!(
        c.estimator.weights.is_file(),
        "the shipped weights are missing"
    );
    c.frame.release = release;
    c.ipc.prefix = prefix.to_string();
    c
}

/// An executive on `config` and a fake plant on a local bus at `prefix`,
/// after 60 good frames on the axis of a 2 m tunnel (Nominal).
pub fn flying_nominal(
    config: Config,
    prefix: &str,
) -> (
    Bus<local::Service>,
    tunnel_executive::Executive<local::Service>,
    FakePlant<local::Service>,
) {
    let bus = Bus::<local::Service>::open("exec", prefix).unwrap();
    let mut exec = tunnel_executive::Executive::new(config, &bus).unwrap();
    let mut plant = FakePlant::new(&bus);
    for _ in 0..60 {
        plant.publish(offset_scan(), 0.0);
        exec.step_data_triggered();
    }
    assert_eq!(plant.newest_command().unwrap().mode(), Some(Mode::Nominal));
    (bus, exec, plant)
}

/// The plant side of the test bench, on either service variant.
pub struct FakePlant<S: Service> {
    pub scans: [Publisher<S, LidarSample, ()>; 2],
    pub scan_notifier: Notifier<S>,
    pub imu: Publisher<S, ImuSample, ()>,
    pub truth: Publisher<S, TruthSample, ()>,
    pub outputs: OutputReader<S>,
    pub seq: u64,
    pub imu_seq: u64,
    pub stamp_ns: u64,
    /// Scan period of the plant's clock, ns (60 Hz unless a test sets it).
    pub period_ns: u64,
    /// Stamp scans and IMU samples with CLOCK_MONOTONIC (a real-time
    /// plant, for time-triggered tests) instead of the simulated clock.
    pub wall_clock: bool,
}

impl<S: Service> FakePlant<S> {
    /// Opens the plant's ports; the executive must exist (it makes the output board).
    pub fn new(bus: &Bus<S>) -> Self {
        Self {
            scans: Mount::BOTH.map(|m| bus.publisher(&m.topic()).unwrap()),
            scan_notifier: bus.notifier(SCAN).unwrap(),
            imu: bus.publisher(&IMU_TOPIC).unwrap(),
            truth: bus.publisher(&TRUTH_TOPIC).unwrap(),
            outputs: bus.open_output_board().unwrap(),
            seq: 0,
            imu_seq: 0,
            stamp_ns: 1_000_000_000,
            period_ns: 16_666_667,
            wall_clock: false,
        }
    }

    /// Advances one scan period, publishes 4 level IMU samples, then `scan`
    /// (with its seq and stamp set) and its truth ψd.
    pub fn publish(&mut self, mut scan: ScanSample, psi_d: f32) {
        let frame_ns = self.period_ns;
        if self.wall_clock {
            self.stamp_ns = tunnel_timing::now_ns().saturating_sub(frame_ns);
        }
        for k in 1..=4u64 {
            self.imu_seq += 1;
            let mut s = ImuSample::zeroed();
            s.seq = self.imu_seq;
            s.stamp_ns = self.stamp_ns + k * frame_ns / 4;
            s.accel_mps2 = [0.0, 0.0, 9.806_65];
            self.imu.send_copy(s).unwrap();
        }
        self.stamp_ns += frame_ns;
        self.seq += 1;
        scan.seq = self.seq;
        scan.stamp_ns = self.stamp_ns;
        let mut t = TruthSample::zeroed();
        t.scan_seq = self.seq;
        t.stamp_ns = self.stamp_ns;
        t.psi_d_rad = psi_d;
        self.truth.send_copy(t).unwrap();
        self.send_sweeps(&scan);
        self.scan_notifier.notify().unwrap();
    }

    /// Sends both sweeps of `scan`, instantaneous, at its seq and stamp.
    pub fn send_sweeps(&self, scan: &ScanSample) {
        for (p, s) in self.scans.iter().zip(scan.split(0)) {
            p.send_copy(s).unwrap();
        }
    }

    /// The newest command, if the executive has sent one.
    pub fn newest_command(&self) -> Option<CommandSample> {
        let c = self.outputs.command();
        (c.seq > 0).then_some(c)
    }

    /// Checks the newest command and telemetry answer the newest scan.
    pub fn assert_answered(&self) {
        assert_eq!(
            self.outputs.command().scan_seqs,
            [self.seq; 2],
            "the command answers the scan"
        );
        assert_eq!(self.outputs.telemetry().scan_seqs, [self.seq; 2]);
    }
}

/// A scan from 1.4 m left of the axis of a 2 m circular tunnel (outside the
/// deadband: |c| + rsc = 2.2 m > rc ≈ 1.9 m).
pub fn offset_scan() -> ScanSample {
    SyntheticTunnel::circle(2.0).with_offset(1.4, 0.0).scan()
}

/// The shipped CNN with `bias_deg` added to its output: a network that is
/// wrong by that angle where the truth is ψd = 0 (its raw output is shifted
/// by the raw angle its calibration reports as `bias_deg`).
pub fn biased_cnn(config: &Config, bias_deg: f32) -> YawNet {
    let mut w = load_weights(&config.estimator.weights).unwrap();
    let unit = w.manifest.normalisation.output_scale_rad;
    let raw = w
        .manifest
        .calibration
        .as_ref()
        .map_or(f64::from(bias_deg.to_radians()), |c| {
            c.invert(f64::from(bias_deg.to_radians()))
        }) as f32;
    let b = w.tensors.get_mut("l4.bias").unwrap();
    for v in &mut b.values {
        *v += raw / unit;
    }
    YawNet::new(&w).unwrap()
}
