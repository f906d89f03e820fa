//! Sample bytes are untrusted input. Arbitrary bytes, reinterpreted as every
//! input sample type (each LiDAR's sweep, IMU, ground truth), go through the
//! executive's real frame path (the runner's pairing, [`PairJudge`], then
//! [`Frame::run`], built from a [`Config`] as the executive builds it). For every case: no panic, a bounded frame time, and a command
//! that is either Hover with zero velocity or finite and within the
//! configured limits (0 ≤ vx ≤ vmax, |vy| ≤ max_vy, |vz| ≤ max_vz,
//! |yaw rate| ≤ max_yaw_rate), stamped with the frame's own `seq`.
//!
//! The byte patterns mix what a fuzzer would find slowly: all-random bytes,
//! a valid scan of a synthetic tunnel with a few fields overwritten (so the
//! whole task table runs on nearly valid data), and special values (NaN,
//! ±inf, subnormals, huge counts) written at random offsets.
//!
//! `TUNNEL_FUZZ_CASES` sets the number of cases (default 100 000; each case
//! runs three frames); the executive's CI runs the default.

use core::mem::size_of;
use proptest::prelude::*;
use proptest::test_runner::{Config as RunnerConfig, TestRunner};
use std::cell::RefCell;
use std::time::{Duration, Instant};
use tunnel_executive::config::Estimator;
use tunnel_executive::pairing::{PairJudge, SweepView};
use tunnel_executive::{Config, Frame, FrameInput};
use tunnel_ipc::*;
use tunnel_tasks::synthetic::SyntheticTunnel;

/// Longest accepted wall time of one frame (generous: the VM's scheduling
/// tail is milliseconds; an unbounded loop is seconds or forever).
const FRAME_LIMIT: Duration = Duration::from_millis(500);

/// One overwrite of a sample's bytes.
#[derive(Debug, Clone, Copy)]
struct Patch {
    /// Byte offset (taken modulo the sample size, 4-aligned for values).
    offset: usize,
    /// 0–7: which special value to write (see [`Patch::value`]).
    kind: u8,
    /// Raw bits for kind 0.
    raw: u32,
}

impl Patch {
    fn value(&self) -> u32 {
        match self.kind {
            0 => self.raw,
            1 => f32::NAN.to_bits(),
            2 => f32::INFINITY.to_bits(),
            3 => f32::NEG_INFINITY.to_bits(),
            4 => f32::MAX.to_bits(),
            5 => 1e-40f32.to_bits(),
            6 => (-(self.raw as f32)).to_bits(),
            _ => u32::MAX,
        }
    }

    fn apply(&self, bytes: &mut [u8]) {
        let at = (self.offset % bytes.len()) & !3;
        if let Some(dst) = bytes.get_mut(at..at + 4) {
            dst.copy_from_slice(&self.value().to_ne_bytes());
        }
    }
}

/// How a sample's bytes start before the patches.
#[derive(Debug, Clone, Copy)]
enum Base {
    /// All zero.
    Zero,
    /// A valid sample (a scan of a synthetic tunnel, a level IMU reading).
    Valid,
    /// Pseudo-random bytes from this seed.
    Random(u64),
}

/// The bytes of one sample.
#[derive(Debug, Clone)]
struct Bytes {
    base: Base,
    patches: Vec<Patch>,
}

/// One frame's inputs, as bytes.
#[derive(Debug, Clone)]
struct FrameBytes {
    /// The top and the bottom LiDAR's sweep (`None`: none this frame).
    sweeps: [Option<Bytes>; 2],
    imu: Vec<Bytes>,
    truth: Bytes,
}

fn patch() -> impl Strategy<Value = Patch> {
    (any::<usize>(), 0u8..8, any::<u32>()).prop_map(|(offset, kind, raw)| Patch {
        offset,
        kind,
        raw,
    })
}

fn bytes() -> impl Strategy<Value = Bytes> {
    let base = prop_oneof![
        1 => Just(Base::Zero),
        3 => Just(Base::Valid),
        2 => any::<u64>().prop_map(Base::Random),
    ];
    (base, prop::collection::vec(patch(), 0..12))
        .prop_map(|(base, patches)| Bytes { base, patches })
}

fn frame_bytes() -> impl Strategy<Value = FrameBytes> {
    (
        prop::option::weighted(0.9, bytes()),
        prop::option::weighted(0.9, bytes()),
        prop::collection::vec(bytes(), 0..5),
        bytes(),
    )
        .prop_map(|(top, bottom, imu, truth)| FrameBytes {
            sweeps: [top, bottom],
            imu,
            truth,
        })
}

/// splitmix64: cheap pseudo-random bytes for [`Base::Random`].
fn fill_random(seed: u64, bytes: &mut [u8]) {
    let mut x = seed;
    for chunk in bytes.chunks_mut(8) {
        x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = x;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        chunk.copy_from_slice(&z.to_ne_bytes()[..chunk.len()]);
    }
}

/// `spec`'s bytes reinterpreted as a `T` (every bit pattern of these
/// integer-and-float samples is a value).
fn sample<T: Zeroed + Copy>(spec: &Bytes, valid: &T) -> T {
    let mut v = *valid;
    // SAFETY: `T` is a sealed `repr(C)` sample of integers and floats
    // (`Zeroed`): any bytes are a valid `T`, and the slice covers exactly it.
    let bytes =
        unsafe { core::slice::from_raw_parts_mut((&mut v as *mut T).cast::<u8>(), size_of::<T>()) };
    match spec.base {
        Base::Zero => bytes.fill(0),
        Base::Valid => {}
        Base::Random(seed) => fill_random(seed, bytes),
    }
    for p in &spec.patches {
        p.apply(bytes);
    }
    v
}

fn level_imu(stamp_ns: u64) -> ImuSample {
    let mut s = ImuSample::zeroed();
    s.accel_mps2 = [0.0, 0.0, 9.806_65];
    s.seq = 1;
    s.stamp_ns = stamp_ns;
    s
}

/// Checks one command against the configuration's limits.
fn check(config: &Config, frames: u64, c: &CommandSample) -> Result<(), TestCaseError> {
    let v = [c.vx_mps, c.vy_mps, c.vz_mps, c.yaw_rate_radps];
    match c.mode() {
        Some(Mode::Hover) => prop_assert_eq!(v, [0.0; 4], "hover must be a zero command"),
        Some(Mode::Nominal | Mode::Degraded) => {
            let k = &config.control;
            prop_assert!(v.iter().all(|x| x.is_finite()), "non-finite {:?}", v);
            prop_assert!((0.0..=k.vmax_mps).contains(&c.vx_mps), "vx {}", c.vx_mps);
            prop_assert!(c.vy_mps.abs() <= k.max_vy_mps, "vy {}", c.vy_mps);
            prop_assert!(c.vz_mps.abs() <= k.max_vz_mps, "vz {}", c.vz_mps);
            prop_assert!(
                c.yaw_rate_radps.abs() <= k.max_yaw_rate_radps,
                "yaw rate {}",
                c.yaw_rate_radps
            );
        }
        None => prop_assert!(false, "unknown mode code {}", c.mode),
    }
    prop_assert_eq!(c.seq, frames, "the command is numbered by the frame");
    Ok(())
}

/// A frame and its configuration, run case after case (state carries over,
/// as it does in flight).
struct Subject {
    config: Config,
    frame: Frame,
    pairing: PairJudge,
    /// The newest sweep of each LiDAR, as the runner holds them.
    held: [Option<LidarSample>; 2],
    /// Commands that were not Hover (so the limit checks ran).
    moving: u64,
}

impl Subject {
    fn new(estimator: Estimator, cross_check: bool) -> Self {
        let mut config = Config::default();
        config.set_estimator(estimator);
        config.estimator.cross_check = cross_check;
        let frame = Frame::new(&config).expect("frame from the configuration");
        let pairing = PairJudge::new(
            config.lidar.max_pair_skew_ns(),
            config.health.max_scan_age_ns(),
        );
        Self {
            config,
            frame,
            pairing,
            held: [None, None],
            moving: 0,
        }
    }

    /// Runs `case` (three frames) and checks every command.
    fn run(&mut self, case: &[FrameBytes], valid: &ScanSample) -> Result<(), TestCaseError> {
        let (mut command, mut telemetry) = (CommandSample::zeroed(), TelemetrySample::zeroed());
        // Each case starts as after a restart of the sensors: pairing afresh
        // and the attitude filter restarted (their state is the last stamp
        // of each source, which one random stamp would put beyond every later
        // valid one). The frame's other state carries over.
        self.pairing = PairJudge::new(
            self.config.lidar.max_pair_skew_ns(),
            self.config.health.max_scan_age_ns(),
        );
        self.held = [None, None];
        for (i, f) in case.iter().enumerate() {
            // A valid sweep is a new one each frame (else perception would
            // not run on it); the bytes may still overwrite seq and stamp.
            let n = self.frame.frames() + 1;
            let mut template = *valid;
            template.seq = n;
            template.stamp_ns = 1_000_000_000 + n * 16_666_667;
            let templates = template.split(0);
            for (k, bytes) in f.sweeps.iter().enumerate() {
                if let Some(b) = bytes {
                    self.held[k] = Some(sample(b, &templates[k]));
                }
            }
            let imu: Vec<ImuSample> = (1u64..)
                .zip(&f.imu)
                .map(|(k, b)| {
                    sample(
                        b,
                        &level_imu(template.stamp_ns - 16_666_667 + k * 4_000_000),
                    )
                })
                .collect();
            let truth: TruthSample = sample(&f.truth, &TruthSample::zeroed());
            let views = self.held.map(|s| {
                s.map(|s| SweepView {
                    seq: s.seq,
                    stamp_ns: s.scan.stamp_ns,
                    end_ns: s.end_ns(),
                })
            });
            let p = self.pairing.judge(views, None);
            // Lock-step takes the frame clock from the sweeps' own stamps.
            let now_ns = if p.new_sweep {
                p.reference_ns
            } else {
                1_000_000_000
            };
            let sweeps = self.held.each_ref().map(Option::as_ref);
            let input = FrameInput {
                truth_psi_rad: Some(truth.psi_d_rad),
                imu_restarted: i == 0,
                ..FrameInput::paired(now_ns, now_ns, sweeps, &p, now_ns)
            };
            let start = Instant::now();
            self.frame
                .run(&input, &mut imu.into_iter(), &mut command, &mut telemetry);
            let took = start.elapsed();
            prop_assert!(took < FRAME_LIMIT, "a frame took {:?}", took);
            check(&self.config, self.frame.frames(), &command)?;
            self.moving += u64::from(command.mode() != Some(Mode::Hover));
        }
        Ok(())
    }
}

#[test]
fn arbitrary_sample_bytes_never_panic_and_every_command_is_safe() {
    let cases: u32 = std::env::var("TUNNEL_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100_000);
    let valid = SyntheticTunnel::circle(2.0).scan();
    // The shipped configuration (CNN cross-checked by the geometric
    // estimator), the geometric estimator alone, ground truth (whose ψd
    // comes from the truth sample's bytes) and the multi-scan estimate.
    let subjects = RefCell::new([
        Subject::new(Estimator::Cnn, true),
        Subject::new(Estimator::Geometric, false),
        Subject::new(Estimator::Truth, false),
        Subject::new(Estimator::MultiScan, false),
    ]);
    let mut runner = TestRunner::new(RunnerConfig {
        cases,
        failure_persistence: None,
        ..RunnerConfig::default()
    });
    let strategy = (0usize..4, prop::collection::vec(frame_bytes(), 3));
    let start = Instant::now();
    let result = runner.run(&strategy, |(which, case)| {
        subjects.borrow_mut()[which].run(&case, &valid)
    });
    let took = start.elapsed();
    println!("{cases} cases of 3 frames in {took:.1?}");
    if let Err(e) = result {
        panic!("{e}");
    }
    let frames: u64 = subjects.borrow().iter().map(|s| s.frame.frames()).sum();
    assert_eq!(frames, 3 * u64::from(cases), "every case ran its frames");
    let moving: Vec<u64> = subjects.borrow().iter().map(|s| s.moving).collect();
    println!("commands other than Hover per configuration: {moving:?}");
    assert!(
        moving.iter().all(|&m| m > 0),
        "the limits were never checked on a moving command: {moving:?}"
    );
}
