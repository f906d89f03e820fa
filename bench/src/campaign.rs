//! The fault campaign (`tunnel faults`): one closed-loop flight per fault, the executive
//! and the plant as two processes as in `tunnel fly`, the fault injected by the bench (the
//! plant process, or this orchestrator for a restart), and each flight judged against
//! [`crate::fault_expect::EXPECTATIONS`].
//!
//! A killed plant leaves no record: for [`Fault::PlantKill`] an observer on the output
//! board records the executive's commands instead.

use crate::child::{ChildError, Reaped, ScratchDir, unique_prefix};
use crate::fault::{CNN_BIAS_RAD, Fault, Injection};
use crate::fault_expect::{
    Frame, Thresholds, Verdict, expectation_in, frames_after_last_scan, judge,
};
use crate::report::FlightReport;
use crate::row::Row;
use iceoryx2::prelude::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use tunnel_ipc::{Bus, CommandSample};
use tunnel_models::weights::{load_weights, write_manifest};

/// The radius of the tunnel wider than the envelope, m.
pub const WIDE_RADIUS_M: f64 = 12.0;

/// Where the vehicle starts in the wide tunnel: x, y, z, yaw (3 m off the axis, 0.3 rad off
/// its direction; 16 m from the capped end, so that the rings, reaching r behind, see the
/// tunnel's wall and not the cap: the cap is the stop's case, not the envelope's).
pub const WIDE_START: &str = "16,3,0,0.3";

/// How far the wide-tunnel flight goes, m (the generated straight tunnel is 60 m long).
pub const WIDE_DISTANCE_M: f64 = 40.0;

/// The longest one flight may take, wall clock.
const FLIGHT_WALL_LIMIT: Duration = Duration::from_secs(180);

/// How long the observer keeps watching the executive after the plant died, wall clock.
const AFTER_PLANT_DEATH: Duration = Duration::from_secs(1);

/// The most executives a restart flight starts after the stopped one (each exits at once
/// while the plant still holds the old run's board).
const MAX_RESTARTS: u32 = 50;

/// Extra simulated time a restart flight gets: the plant flies on while the new executive
/// starts, s.
const RESTART_EXTRA_S: f64 = 6.0;

/// Why the campaign could not fly a fault.
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    /// A child process could not be started or waited for.
    #[error("{what}: {source}")]
    Spawn {
        /// Which process.
        what: &'static str,
        /// Why.
        source: std::io::Error,
    },
    /// Stopping or waiting for a child failed.
    #[error(transparent)]
    Child(#[from] ChildError),
    /// A file could not be read or written.
    #[error("{path}: {detail}")]
    File {
        /// The file.
        path: PathBuf,
        /// Why.
        detail: String,
    },
    /// The observer could not open the bus.
    #[error("observing the executive: {0}")]
    Observer(String),
    /// A flight took longer than its wall-clock limit.
    #[error("the {0} flight did not end within its wall-clock limit")]
    Timeout(&'static str),
    /// `tunnel gen` failed.
    #[error("generating the wide tunnel failed: {0}")]
    Gen(String),
}

fn file_err(path: &Path, e: impl std::fmt::Display) -> CampaignError {
    CampaignError::File {
        path: path.to_path_buf(),
        detail: e.to_string(),
    }
}

/// What the campaign flies and with what.
#[derive(Debug, Clone)]
pub struct Campaign {
    /// The `tunnel` executable.
    pub exe: PathBuf,
    /// `tunnel sim` arguments of the course (e.g. `--scenario double-s`).
    pub course: Vec<String>,
    /// The executive's configuration.
    pub exec_config: PathBuf,
    /// The same with the biased CNN weights.
    pub biased_config: PathBuf,
    /// Simulated time of injection, s.
    pub at_s: f64,
    /// Simulated time flown after it, s.
    pub observe_s: f64,
    /// Sensor-noise seed.
    pub seed: u64,
    /// Time-triggered executive and real-time plant instead of lock-step.
    pub realtime: bool,
    /// The executive's CPU, for the hog.
    pub hog_cpu: Option<usize>,
    /// The hog's SCHED_FIFO priority (above the executive's).
    pub hog_priority: i32,
    /// Thresholds of the detection rules.
    pub thresholds: Thresholds,
    /// Scratch directory of the whole campaign.
    pub scratch: PathBuf,
}

/// One fault's flight and verdict.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FaultResult {
    /// The fault's name.
    pub fault: &'static str,
    /// What the safety case demands.
    pub expected: String,
    /// How the flight measured up.
    #[serde(flatten)]
    pub verdict: Verdict,
    /// The executive's scheduling policy as it reported it (`None`: no summary).
    pub executive_policy: Option<String>,
}

/// The flight record the plant writes.
#[derive(serde::Deserialize)]
struct Record {
    report: FlightReport,
    rows: Vec<Row>,
}

impl Campaign {
    /// Flies `fault` once and judges it.
    pub fn run(&self, fault: Fault) -> Result<FaultResult, CampaignError> {
        let prefix = unique_prefix(&format!("faults-{}", fault.name()));
        let dir = ScratchDir::create(&prefix.replace('/', "-"))?;
        let summary = dir.path().join("exec-summary.json");
        let record = dir.path().join("flight.json");
        let mut exec = self.spawn_exec(fault, &prefix, &summary)?;
        let observer = match fault {
            Fault::PlantKill => Some(Observer::open(&prefix)?),
            _ => None,
        };
        let sim_log = dir.path().join("sim.log");
        let mut sim = self.spawn_sim(fault, &prefix, &record, &sim_log, exec.id())?;
        let mut restarts = 0;
        let mut cmds = Vec::new();
        let start = Instant::now();
        loop {
            if let Some(o) = &observer {
                o.poll(&mut cmds);
            }
            if sim.try_wait()?.is_some() {
                break;
            }
            // As a supervisor would: start the executive again whenever it has exited (the
            // stopped one, then any that found the old board still held and gave up).
            if fault == Fault::ExecRestart && restarts < MAX_RESTARTS && exec.try_wait()?.is_some()
            {
                exec = self.spawn_exec(fault, &prefix, &summary)?;
                restarts += 1;
            }
            // Dropping the children on the way out kills them.
            if tunnel_timing::signals::termination_requested() {
                return Err(ChildError::Stopped.into());
            }
            if start.elapsed() > FLIGHT_WALL_LIMIT {
                return Err(CampaignError::Timeout(fault.name()));
            }
            let pause = if observer.is_some() { 200 } else { 5_000 };
            std::thread::sleep(Duration::from_micros(pause));
        }
        if let Some(o) = &observer {
            let after = Instant::now();
            while after.elapsed() < AFTER_PLANT_DEATH {
                o.poll(&mut cmds);
                std::thread::sleep(Duration::from_micros(200));
            }
        }
        drop(observer);
        exec.terminate(Duration::from_secs(5))?;
        let exp = expectation_in(fault, self.realtime);
        let verdict = if fault == Fault::PlantKill {
            let frames = frames_after_last_scan(&cmds);
            judge(exp, &self.thresholds, &frames, None, None)
        } else {
            let rec = read_record(&record).map_err(|e| with_log(e, &sim_log))?;
            let frames: Vec<Frame> = rec.rows.iter().map(Frame::from_row).collect();
            let clearance = Some(rec.report.min_clearance_m);
            judge(
                exp,
                &self.thresholds,
                &frames,
                Some(rec.report.collisions),
                clearance,
            )
        };
        Ok(FaultResult {
            fault: fault.name(),
            expected: exp.describe(),
            verdict,
            executive_policy: read_policy(&summary),
        })
    }

    fn spawn_exec(
        &self,
        fault: Fault,
        prefix: &str,
        summary: &Path,
    ) -> Result<Reaped, CampaignError> {
        let config = if fault == Fault::CnnBias {
            &self.biased_config
        } else {
            &self.exec_config
        };
        let release = if self.realtime { "time" } else { "data" };
        let child = Command::new(&self.exe)
            .arg("exec")
            .arg("--config")
            .arg(config)
            .args(["--prefix", prefix, "--release", release])
            .arg("--summary")
            .arg(summary)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|source| CampaignError::Spawn {
                what: "starting the executive",
                source,
            })?;
        Ok(Reaped::new(child))
    }

    fn spawn_sim(
        &self,
        fault: Fault,
        prefix: &str,
        record: &Path,
        log: &Path,
        exec_pid: Option<u32>,
    ) -> Result<Reaped, CampaignError> {
        let extra_s = if fault == Fault::ExecRestart {
            RESTART_EXTRA_S
        } else {
            0.0
        };
        let mut c = Command::new(&self.exe);
        c.arg("sim");
        if fault == Fault::WideTunnel {
            c.args(self.wide_course()?);
        } else {
            c.args(&self.course);
        }
        c.args(["--prefix", prefix, "--seed", &self.seed.to_string()])
            .args([
                "--max-time",
                &(self.at_s + self.observe_s + extra_s).to_string(),
            ])
            .arg("--record")
            .arg(record)
            .args([
                "--fault",
                fault.name(),
                "--fault-at-s",
                &self.at_s.to_string(),
            ])
            .args(["--fault-priority", &self.hog_priority.to_string()])
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(log).map_err(|e| file_err(log, e))?);
        if let Some(pid) = exec_pid.filter(|_| fault.injection() == Injection::Process) {
            c.args(["--fault-pid", &pid.to_string()]);
        }
        if let Some(cpu) = self.hog_cpu {
            c.args(["--fault-cpu", &cpu.to_string()]);
        }
        if self.realtime {
            c.arg("--realtime");
        }
        let child = c.spawn().map_err(|source| CampaignError::Spawn {
            what: "starting the plant",
            source,
        })?;
        Ok(Reaped::new(child))
    }

    /// The wide tunnel's course arguments, generating it on first use.
    fn wide_course(&self) -> Result<Vec<String>, CampaignError> {
        let mesh = self.scratch.join("wide.obj");
        let axis = self.scratch.join("wide.csv");
        if !mesh.exists() {
            let out = Command::new(&self.exe)
                .args(["gen", "--shape", "straight", "--radius"])
                .arg(WIDE_RADIUS_M.to_string())
                .arg("--out")
                .arg(&mesh)
                .arg("--axis")
                .arg(&axis)
                .output()
                .map_err(|source| CampaignError::Spawn {
                    what: "running tunnel gen",
                    source,
                })?;
            if !out.status.success() {
                return Err(CampaignError::Gen(
                    String::from_utf8_lossy(&out.stderr).into(),
                ));
            }
        }
        Ok(vec![
            "--mesh".into(),
            mesh.display().to_string(),
            "--axis".into(),
            axis.display().to_string(),
            format!("--start={WIDE_START}"),
            "--distance".into(),
            WIDE_DISTANCE_M.to_string(),
        ])
    }
}

/// Watches the executive's commands on the output board.
struct Observer {
    _bus: Bus<ipc::Service>,
    board: tunnel_ipc::OutputReader<ipc::Service>,
}

impl Observer {
    /// Opens the board once the executive has created it (up to 30 s).
    fn open(prefix: &str) -> Result<Observer, CampaignError> {
        let bus = Bus::<ipc::Service>::open("fault-observer", prefix)
            .map_err(|e| CampaignError::Observer(e.to_string()))?;
        let start = Instant::now();
        loop {
            match bus.open_output_board() {
                Ok(board) => return Ok(Observer { _bus: bus, board }),
                Err(e) if start.elapsed() > Duration::from_secs(30) => {
                    return Err(CampaignError::Observer(e.to_string()));
                }
                Err(_) => std::thread::sleep(Duration::from_millis(10)),
            }
        }
    }

    /// Appends the board's command if it is new.
    fn poll(&self, cmds: &mut Vec<CommandSample>) {
        let c = self.board.command();
        if c.seq > 0 && cmds.last().is_none_or(|l: &CommandSample| l.seq != c.seq) {
            cmds.push(c);
        }
    }
}

/// `e` with the last line of the plant's error output, which says why it wrote no record.
fn with_log(e: CampaignError, log: &Path) -> CampaignError {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    match text.lines().find(|l| l.starts_with("Error:")) {
        Some(line) => CampaignError::File {
            path: log.to_path_buf(),
            detail: format!("{e}; the plant said {line}"),
        },
        None => e,
    }
}

/// The raw output shift that the calibration of `manifest` reports as [`CNN_BIAS_RAD`].
fn biased_raw_rad(manifest: &tunnel_models::weights::Manifest) -> f32 {
    manifest
        .calibration
        .as_ref()
        .map_or(f64::from(CNN_BIAS_RAD), |c| {
            c.invert(f64::from(CNN_BIAS_RAD))
        }) as f32
}

fn read_record(path: &Path) -> Result<Record, CampaignError> {
    let text = std::fs::read_to_string(path).map_err(|e| file_err(path, e))?;
    serde_json::from_str(&text).map_err(|e| file_err(path, e))
}

/// `rt.policy` (and priority) of the executive's summary, if it wrote one.
fn read_policy(path: &Path) -> Option<String> {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()?;
    let rt = &v["rt"];
    Some(format!(
        "{} {} on CPUs {}",
        rt["policy"].as_str()?,
        rt["priority"].as_i64()?,
        rt["cpus"]
    ))
}

/// Writes a copy of the CNN weights `src` (with its manifest, hashed anew) to `dst` whose ψd
/// output is shifted by [`CNN_BIAS_RAD`] (exactly so where the truth is ψd = 0): the final
/// layer's bias moves by the raw angle the manifest's calibration reports as that angle, over
/// the manifest's `output_scale_rad`. The executive loads it as it would any weights whose
/// manifest names them: the campaign stands for whoever may write both files.
pub fn write_biased_weights(src: &Path, dst: &Path) -> Result<(), CampaignError> {
    let manifest = load_weights(src).map_err(|e| file_err(src, e))?.manifest;
    let raw = biased_raw_rad(&manifest);
    let shift = raw / manifest.normalisation.output_scale_rad;
    let bytes = std::fs::read(src).map_err(|e| file_err(src, e))?;
    let st = safetensors::SafeTensors::deserialize(&bytes).map_err(|e| file_err(src, e))?;
    let mut tensors: Vec<(String, safetensors::Dtype, Vec<usize>, Vec<u8>)> = st
        .tensors()
        .into_iter()
        .map(|(n, t)| (n, t.dtype(), t.shape().to_vec(), t.data().to_vec()))
        .collect();
    let last = tensors
        .iter_mut()
        .find(|t| t.0 == "l4.bias")
        .ok_or_else(|| file_err(src, "no tensor l4.bias"))?;
    let b = f32::from_le_bytes(last.3[..4].try_into().map_err(|e| file_err(src, e))?);
    last.3[..4].copy_from_slice(&(b + shift).to_le_bytes());
    let views = tensors
        .iter()
        .map(|(n, d, s, data)| {
            safetensors::tensor::TensorView::new(*d, s.clone(), data).map(|v| (n.clone(), v))
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| file_err(dst, e))?;
    safetensors::serialize_to_file(views, None, dst).map_err(|e| file_err(dst, e))?;
    write_manifest(dst, &manifest).map_err(|e| file_err(dst, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_biased_weights_differ_only_in_the_final_bias_by_the_angle_over_the_scale() {
        let src = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../models/weights/yaw_cnn.safetensors"
        ));
        let dir = std::env::temp_dir().join(format!("biased-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let dst = dir.join("biased.safetensors");
        write_biased_weights(src, &dst).unwrap();
        // Its manifest names it: the executive loads it.
        load_weights(&dst).expect("the biased copy loads with its own hash");
        let manifest = std::fs::read_to_string(src.with_extension("json")).unwrap();
        let manifest: serde_json::Value = serde_json::from_str(&manifest).unwrap();
        let scale = manifest["normalisation"]["output_scale_rad"]
            .as_f64()
            .unwrap() as f32;
        let (a, b) = (std::fs::read(src).unwrap(), std::fs::read(&dst).unwrap());
        let (a, b) = (
            safetensors::SafeTensors::deserialize(&a).unwrap(),
            safetensors::SafeTensors::deserialize(&b).unwrap(),
        );
        for (name, t) in a.tensors() {
            let u = b.tensor(&name).unwrap();
            if name == "l4.bias" {
                let f = |d: &[u8]| f32::from_le_bytes(d[..4].try_into().unwrap());
                let shift = f(u.data()) - f(t.data());
                let raw = biased_raw_rad(&load_weights(src).unwrap().manifest);
                assert!((shift * scale - raw).abs() < 1e-5, "{shift}");
                // Reported through the calibration, the shift is the fault's angle.
                let map = *tunnel_models::YawNet::load(&dst).unwrap().output_map();
                assert!((map.apply(raw) - CNN_BIAS_RAD).abs() < 1e-5);
            } else {
                assert_eq!(t.data(), u.data(), "{name}");
            }
        }
        assert!(dst.with_extension("json").exists());
        std::fs::remove_dir_all(&dir).ok();
    }
}
