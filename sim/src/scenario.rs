//! Named scenarios matching the paper's simulations: the tunnel (with a fixed seed), the
//! start pose, the end condition and the speed-law defaults.
//!
//! | name | tunnel | end |
//! | --- | --- | --- |
//! | `straight` | 60 m, circular, r = 2 m, smooth | s = 55 m |
//! | `double-s` | 160 m double-S, horseshoe (floor 1.4 m below the axis), r = 2 m, smooth | s = 155 m |
//! | `eight` | 100 m figure-eight circuit, circular, r = 1 m, smooth | 10 laps |
//! | `rough-triple-s` | 260 m triple-S with 120° bends, r = 2.5 m, roughness 0.4 | s = 255 m |
//! | `bent` | 80 m, one 90° bend, circular, r = 2 m, roughness 0.05 (CNN evaluation) | s = 75 m |
//!
//! ```
//! use tunnel_sim::scenario::Scenario;
//! let sc = Scenario::by_name("eight").unwrap();
//! assert_eq!(sc.spec.radius_m, 1.0);
//! assert!(Scenario::by_name("nine").unwrap_err().to_string().contains("rough-triple-s"));
//! ```

use nalgebra::Isometry3;

use crate::tunnel::{Axis, GenerateError, SectionShape, Shape, Tunnel, TunnelSpec, generate};

/// When a run is over.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EndCondition {
    /// The UAV's nearest axis point reaches this arc length, m (open tunnels).
    DistanceAlongAxis {
        /// Arc length, m.
        s_m: f64,
    },
    /// The UAV completes this many laps of a closed circuit.
    Laps {
        /// Number of laps.
        laps: u32,
    },
}

/// Defaults of the forward-speed law (docs/DESIGN.md, "Control law").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedLaw {
    /// Speed when the free circle is wide, m/s.
    pub vmax_mps: f64,
    /// Speed in narrow spots, m/s.
    pub vmin_mps: f64,
}

/// A named preset.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Preset name.
    pub name: &'static str,
    /// One line on what it reproduces.
    pub description: &'static str,
    /// The tunnel (seed included).
    pub spec: TunnelSpec,
    /// Arc length of the start pose (on the axis, level, aligned with the tangent), m.
    pub start_s_m: f64,
    /// When the run is over.
    pub end: EndCondition,
    /// Speed-law defaults.
    pub speed: SpeedLaw,
}

/// The name matches no preset.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown scenario {name:?}; valid: {}", Scenario::NAMES.join(", "))]
pub struct UnknownScenario {
    /// The name asked for.
    pub name: String,
}

fn spec(shape: Shape, radius_m: f64, roughness: f64, seed: u64) -> TunnelSpec {
    TunnelSpec {
        radius_m,
        roughness,
        seed,
        ..TunnelSpec::new(shape)
    }
}

impl Scenario {
    /// Names of all presets.
    pub const NAMES: [&'static str; 5] =
        ["straight", "double-s", "eight", "rough-triple-s", "bent"];

    /// The preset called `name`.
    pub fn by_name(name: &str) -> Result<Scenario, UnknownScenario> {
        let paper = SpeedLaw {
            vmax_mps: 3.0,
            vmin_mps: 1.0,
        };
        let open_end = |s: &TunnelSpec| EndCondition::DistanceAlongAxis {
            s_m: s.length_m - 5.0,
        };
        let (description, end, start_s_m, spec, speed) = match name {
            "straight" => {
                let s = spec(Shape::Straight, 2.0, 0.0, 1);
                (
                    "straight smooth circular tunnel",
                    open_end(&s),
                    3.0,
                    s,
                    paper,
                )
            }
            "double-s" => {
                let mut s = spec(Shape::DoubleS, 2.0, 0.0, 2);
                s.section = SectionShape::Horseshoe { floor_depth_m: 1.4 };
                (
                    "paper Fig. short-plain: smooth double-S, horseshoe section, r = 2 m",
                    open_end(&s),
                    3.0,
                    s,
                    paper,
                )
            }
            "eight" => {
                let s = spec(Shape::Eight, 1.0, 0.0, 3);
                let end = EndCondition::Laps { laps: 10 };
                (
                    "paper Fig. ocho: figure-eight circuit, r = 1 m, 10 laps at 3 m/s",
                    end,
                    0.0,
                    s,
                    SpeedLaw {
                        vmax_mps: 3.0,
                        vmin_mps: 3.0,
                    },
                )
            }
            "rough-triple-s" => {
                let mut s = spec(Shape::TripleS, 2.5, 0.4, 4);
                s.turn_deg = 120.0;
                (
                    "paper Fig. tough: rough triple-S, sharp bends, narrow spots",
                    open_end(&s),
                    3.0,
                    s,
                    paper,
                )
            }
            "bent" => {
                let s = spec(Shape::Curve, 2.0, 0.05, 5);
                (
                    "bent tunnel for the CNN yaw evaluation (not a training seed)",
                    open_end(&s),
                    3.0,
                    s,
                    SpeedLaw {
                        vmax_mps: 2.0,
                        vmin_mps: 1.0,
                    },
                )
            }
            _ => {
                return Err(UnknownScenario {
                    name: name.to_string(),
                });
            }
        };
        let name = Scenario::NAMES
            .iter()
            .copied()
            .find(|n| *n == name)
            .unwrap_or("straight");
        Ok(Scenario {
            name,
            description,
            spec,
            start_s_m,
            end,
            speed,
        })
    }

    /// Generates the scenario's tunnel.
    pub fn generate(&self) -> Result<Tunnel, GenerateError> {
        generate(&self.spec)
    }

    /// The start pose: on the axis at `start_s_m`, level, nose along the tangent (world←body).
    pub fn start_pose(&self, axis: &Axis) -> Isometry3<f64> {
        axis.pose_at(self.start_s_m)
    }

    /// Distance to fly along the axis from the start until the run is over, m.
    pub fn target_progress_m(&self, axis: &Axis) -> f64 {
        match self.end {
            EndCondition::DistanceAlongAxis { s_m } => s_m - self.start_s_m,
            EndCondition::Laps { laps } => f64::from(laps) * axis.length_m(),
        }
    }
}

/// Unwraps the nearest-axis arc length into distance flown along the axis (laps counted on a
/// circuit), for end conditions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    last_s_m: f64,
    /// Signed distance along the axis since the start, m.
    pub progress_m: f64,
}

impl Progress {
    /// Starts at arc length `s_m`.
    pub fn new(s_m: f64) -> Progress {
        Progress {
            last_s_m: s_m,
            progress_m: 0.0,
        }
    }

    /// Adds the step to the new arc length `s_m` (on a circuit, the shorter way round).
    pub fn update(&mut self, s_m: f64, axis: &Axis) -> f64 {
        let mut ds = s_m - self.last_s_m;
        if axis.is_closed() {
            let len = axis.length_m();
            ds = (ds + len / 2.0).rem_euclid(len) - len / 2.0;
        }
        self.last_s_m = s_m;
        self.progress_m += ds;
        self.progress_m
    }
}
