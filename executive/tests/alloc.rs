//! Zero heap allocations per frame, on the configuration that flies: the CNN
//! with the shipped weights (their output shifted by 12°, so the fallback
//! engages on some headings),
//! cross-checked by the geometric estimator, over
//! inter-process iceoryx2 shared memory, in both release modes, through the
//! runner's own per-frame steps ([`Executive::step_data_triggered`] and
//! [`Executive::step_time_triggered`], what `Executive::run` repeats). The
//! scans are ray cast by the simulator in a meshed tunnel; the frames include
//! the fallback to the geometric estimate engaged and not, frames without a
//! new scan, Hover frames on NaN scans, stalls, and frames where the watchdog
//! changes mode. A deliberate allocation inside the counted region is the
//! positive control: the counter must see it. The flight recorder's tap is
//! on: every step pushes its copies, drained between the counted steps (the
//! recorder's own thread allocates as it writes; the frame side must not),
//! and left undrained for a stretch so the full queue drops and counts. The
//! multi-scan estimate (`primary = "multi_scan"`) is counted on the same scans.

mod common;

use common::*;
use iceoryx2::prelude::*;
use nalgebra::{Isometry3, UnitQuaternion};
use rand::SeedableRng;
use tunnel_executive::config::ReleaseMode;
use tunnel_executive::{Executive, RunSummary};
use tunnel_ipc::*;
use tunnel_sim::lidar::{LidarPair, empty_scan_sample};
use tunnel_sim::tunnel::{Shape, TunnelSpec, generate};
use tunnel_sim::world::World;
use tunnel_test_support::{Allocations, CountingAllocator, assert_counting, count_allocations};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// The counts are process-wide: the tests of this binary take turns.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The shipped CNN's output is shifted by this much (below `disagree_rad`,
/// so it still flies Nominal on small headings).
const CNN_BIAS_DEG: f32 = 12.0;

/// Heading offsets of the scan poses from the axis, rad: small ones, where
/// the (biased) CNN steers; −1.0 rad, where the CNN reads too little (about
/// −0.7) and with its bias disagrees with the geometric estimate, which takes
/// over; and 1.3 rad, beyond the geometric estimator's ±60° search, where its
/// fit is outside the envelope and the CNN steers alone (Degraded).
const HEADINGS_RAD: [f64; 6] = [0.0, 0.1, -0.15, -1.0, 1.3, 0.05];

/// Scans per heading.
const SCANS_PER_HEADING: usize = 20;

/// Ray-cast scans of a rough, straight, 2 m tunnel: `SCANS_PER_HEADING` poses
/// along the axis (with a lateral offset) per heading of [`HEADINGS_RAD`].
fn tunnel_scans() -> Vec<ScanSample> {
    let mut spec = TunnelSpec::new(Shape::Straight);
    spec.length_m = 60.0;
    spec.roughness = 0.15;
    let tunnel = generate(&spec).unwrap();
    let world = World::from_tunnel(&tunnel).unwrap();
    let lidars = LidarPair::paper_default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut scans = Vec::new();
    for (h, heading) in HEADINGS_RAD.iter().enumerate() {
        for k in 0..SCANS_PER_HEADING {
            let s_m = 15.0 + (h * SCANS_PER_HEADING + k) as f64 * 0.2;
            let pose: Isometry3<f64> = tunnel.axis.pose_at(s_m)
                * nalgebra::Translation3::new(0.0, 0.3, -0.1)
                * UnitQuaternion::from_euler_angles(0.02, -0.03, *heading);
            let mut scan = empty_scan_sample();
            lidars.cast(&world, &pose, 0, 0, &mut rng, &mut scan);
            scans.push(scan);
        }
    }
    scans
}

/// A scan whose every range is NaN (the Hover case).
fn nan_scan(like: &ScanSample) -> ScanSample {
    let mut nan = *like;
    nan.top.ranges_m = [f32::NAN; MAX_BEAMS];
    nan.bottom.ranges_m = [f32::NAN; MAX_BEAMS];
    nan
}

/// What a counted run saw.
#[derive(Debug, Default)]
struct Tally {
    seen: Allocations,
    frames: u64,
    modes: [u32; 3],
    changes: u32,
    fallback_frames: u32,
    cnn_frames: u32,
}

impl Tally {
    /// Records one counted step and its command's telemetry.
    fn note(&mut self, d: tunnel_executive::health::Decision, n: Allocations, plant: &Plant) {
        self.seen += n;
        self.frames += 1;
        self.modes[d.mode as usize] += 1;
        self.changes += u32::from(d.changed);
        match PsiSource::from_code(plant.outputs.telemetry().psi_source) {
            Some(PsiSource::Geometric) => self.fallback_frames += 1,
            Some(PsiSource::Cnn) => self.cnn_frames += 1,
            _ => {}
        }
    }

    /// Every path was exercised and none allocated.
    fn assert_clean(&self, what: &str, summary: &RunSummary) {
        assert!(
            self.modes.iter().all(|m| *m > 0),
            "{what}: every mode: {self:?}"
        );
        assert!(self.changes >= 6, "{what}: mode changes: {self:?}");
        assert!(
            self.fallback_frames > 0,
            "{what}: the fallback engaged: {self:?}"
        );
        assert!(self.cnn_frames > 0, "{what}: the CNN steered too: {self:?}");
        assert_eq!(
            self.seen.process, 0,
            "{what}: heap allocations (any thread) in {} steps: {self:?}\n{summary:?}",
            self.frames
        );
    }
}

type Plant = FakePlant<ipc::Service>;

/// Counted steps during which the tap is not drained (its queue fills and
/// the frame drops whole steps).
const UNDRAINED: core::ops::Range<usize> = 1_000..1_400;

/// What the tap handed over: records and steps.
#[derive(Debug, Default)]
struct Tapped {
    records: u64,
    steps: u64,
}

impl Tapped {
    /// Drains `reader` (outside the counted region).
    fn drain(&mut self, reader: &mut tunnel_executive::tap::TapReader) {
        while let Some(r) = reader.pop() {
            self.records += 1;
            self.steps += u64::from(matches!(r, tunnel_executive::tap::TapRecord::Step(_)));
        }
    }

    /// The tap carried steps, dropped some while full and counted them in
    /// the summary and the telemetry.
    fn assert_recorded(&self, summary: &RunSummary, plant: &Plant, steps: u64) {
        assert!(self.records > self.steps && self.steps > 0, "{self:?}");
        assert!(
            summary.record_dropped_frames > 0,
            "the full queue dropped: {self:?}"
        );
        assert_eq!(
            self.steps + summary.record_dropped_frames,
            steps,
            "{self:?}"
        );
        assert_eq!(
            plant.outputs.telemetry().record_dropped_frames,
            summary.record_dropped_frames
        );
    }
}

/// The executive of `config` with the shipped CNN biased by [`CNN_BIAS_DEG`].
fn flying_executive(
    config: tunnel_executive::Config,
    bus: &Bus<ipc::Service>,
) -> Executive<ipc::Service> {
    let cnn = biased_cnn(&config, CNN_BIAS_DEG);
    let frame = tunnel_executive::Frame::with_cnn(&config, Some(cnn)).unwrap();
    Executive::with_frame(config, Box::new(frame), bus).unwrap()
}

/// The positive control inside a counted step: a deliberate allocation next
/// to the frame must be counted.
fn assert_a_deliberate_allocation_is_seen(step: impl FnOnce()) {
    let ((), n) = count_allocations(|| {
        step();
        std::hint::black_box(Box::new([0u8; 64]));
    });
    assert!(
        n.thread >= 1 && n.process >= 1,
        "the counter missed a deliberate allocation: {n:?}"
    );
}

/// What the plant sends before frame `k` of a 600-frame cycle: `None` for
/// no new scan (a stalled plant), else the scan (NaN in two bursts).
fn cycle_scan<'a>(
    k: usize,
    scans: &'a [ScanSample],
    nan: &'a ScanSample,
) -> Option<&'a ScanSample> {
    match k % 600 {
        100..=104 | 400..=402 => Some(nan),
        250..=253 => None,
        c => scans.get(c % scans.len()),
    }
}

#[test]
fn lock_step_frames_of_the_flying_configuration_allocate_nothing() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    assert_counting();
    let scans = tunnel_scans();
    let nan = nan_scan(&scans[0]);
    let p = prefix("alloc-data");
    let bus = Bus::<ipc::Service>::open("exec", &p).unwrap();
    let mut exec = flying_executive(flying_config(&p, ReleaseMode::Data), &bus);
    // Certification's per-frame records are on the frame path too.
    exec.record_frames(5_000);
    let mut reader = exec.tap(tunnel_executive::tap::DEFAULT_CAPACITY);
    let mut tapped = Tapped::default();
    let mut plant = FakePlant::new(&bus);
    // Warm up: one whole cycle, every path once.
    for k in 0..600 {
        match cycle_scan(k, &scans, &nan) {
            Some(s) => plant.publish(*s, 0.0),
            None => {
                plant.scan_notifier.notify().unwrap();
            }
        }
        exec.step_data_triggered();
        tapped.drain(&mut reader);
    }
    let mut tally = Tally::default();
    let mut holds = 0;
    for k in 0..3_000 {
        let scan = cycle_scan(k, &scans, &nan);
        match scan {
            Some(s) => plant.publish(*s, 0.0),
            // No new scan: a bare wake-up, then the data timeout (Hover).
            None => {
                plant.scan_notifier.notify().unwrap();
            }
        }
        let (d, n) = count_allocations(|| exec.step_data_triggered());
        tally.note(d, n, &plant);
        if !UNDRAINED.contains(&k) {
            tapped.drain(&mut reader);
        }
        if scan.is_some() {
            plant.assert_answered();
        } else {
            assert_eq!(d.mode, Mode::Hover);
            holds += 1;
        }
    }
    let summary = exec.summary();
    assert_eq!(summary.data_timeouts, 4 + holds);
    tally.assert_clean("lock-step", &summary);
    // Every frame and hold of the warm-up and the counted run is a step.
    tapped.assert_recorded(&summary, &plant, 600 + 3_000);
    assert_a_deliberate_allocation_is_seen(|| {
        plant.publish(scans[0], 0.0);
        exec.step_data_triggered();
    });
    // Every frame (not the holds) was recorded: 596 of the warm-up, the
    // counted ones and the control's.
    assert_eq!(
        exec.frame_records().len() as u64,
        596 + 3_000 - holds + 1,
        "{holds} holds"
    );
}

#[test]
fn time_triggered_frames_of_the_flying_configuration_allocate_nothing() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    assert_counting();
    let scans = tunnel_scans();
    let nan = nan_scan(&scans[0]);
    let p = prefix("alloc-time");
    let bus = Bus::<ipc::Service>::open("exec", &p).unwrap();
    let mut config = flying_config(&p, ReleaseMode::Time);
    // 200 Hz, so the test takes seconds; every budget still fits the period.
    config.frame.rate_hz = 200.0;
    config.frame.align_to_scan = true;
    config.frame.scan_phase_offset_us = 1000;
    let period_ns = config.frame.period_ns();
    let mut exec = flying_executive(config, &bus);
    exec.record_frames(5_000);
    let mut reader = exec.tap(tunnel_executive::tap::DEFAULT_CAPACITY);
    let mut tapped = Tapped::default();
    let mut plant = FakePlant::new(&bus);
    plant.wall_clock = true;
    plant.period_ns = period_ns;
    let mut trigger = exec.time_trigger().unwrap();
    // Every third frame has no new scan (a LiDAR slower than the frame).
    let send = |k: usize, plant: &mut Plant| {
        if k % 3 != 2
            && let Some(s) = cycle_scan(k, &scans, &nan)
        {
            plant.publish(*s, 0.0);
        }
    };
    for k in 0..600 {
        send(k, &mut plant);
        exec.step_time_triggered(&mut trigger);
        tapped.drain(&mut reader);
    }
    let mut tally = Tally::default();
    for k in 0..1_800 {
        send(k, &mut plant);
        let (d, n) = count_allocations(|| exec.step_time_triggered(&mut trigger));
        tally.note(d, n, &plant);
        if !UNDRAINED.contains(&k) {
            tapped.drain(&mut reader);
        }
    }
    let summary = exec.summary();
    assert_eq!(summary.frames, 2_400);
    tally.assert_clean("time-triggered", &summary);
    tapped.assert_recorded(&summary, &plant, 2_400);
    assert_a_deliberate_allocation_is_seen(|| {
        exec.step_time_triggered(&mut trigger);
    });
    assert_eq!(exec.frame_records().len(), 2_401);
}

#[test]
fn lock_step_frames_of_the_multi_scan_estimate_allocate_nothing() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    assert_counting();
    let scans = tunnel_scans();
    let nan = nan_scan(&scans[0]);
    let p = prefix("alloc-multi");
    let bus = Bus::<ipc::Service>::open("exec", &p).unwrap();
    let mut config = flying_config(&p, ReleaseMode::Data);
    config.set_estimator(tunnel_executive::config::Estimator::MultiScan);
    let mut exec = flying_executive(config, &bus);
    let mut plant = FakePlant::new(&bus);
    let step = |k: usize, plant: &mut Plant| match cycle_scan(k, &scans, &nan) {
        Some(s) => plant.publish(*s, 0.0),
        None => {
            plant.scan_notifier.notify().unwrap();
        }
    };
    for k in 0..600 {
        step(k, &mut plant);
        exec.step_data_triggered();
    }
    let (mut seen, mut multi_scan_frames, mut hover_frames) = (Allocations::default(), 0, 0);
    for k in 0..1_200 {
        step(k, &mut plant);
        let (d, n) = count_allocations(|| exec.step_data_triggered());
        seen += n;
        hover_frames += u32::from(d.mode == Mode::Hover);
        let source = PsiSource::from_code(plant.outputs.telemetry().psi_source);
        multi_scan_frames += u32::from(source == Some(PsiSource::MultiScan));
    }
    assert!(
        multi_scan_frames > 500 && hover_frames > 0,
        "{multi_scan_frames} {hover_frames}"
    );
    assert_eq!(seen.process, 0, "heap allocations in 1200 steps");
    assert_a_deliberate_allocation_is_seen(|| {
        plant.publish(scans[0], 0.0);
        exec.step_data_triggered();
    });
}
