//! The whole geometric frame in one call, for tests, benches and the demo:
//! fusion → raster → section → simplify → polylabel → control, given ψd (the
//! CNN runs elsewhere). The executive calls the steps one by one instead, to
//! time each and to handle each failure; this chain is the reference order.
//!
//! ```
//! use tunnel_tasks::chain::{Chain, ChainConfig};
//! use tunnel_tasks::synthetic::SyntheticTunnel;
//! let scan = SyntheticTunnel::circle(2.0).with_offset(1.3, 0.0).scan();
//! let mut chain = Box::new(Chain::new(&scan, ChainConfig::default()).unwrap());
//! let out = chain.step(&scan, 0.0, 0.0, 0.0, 1.0 / 60.0).unwrap();
//! // The centre is 1.3 m to the right (−y), outside the deadband: the UAV moves right.
//! assert!((out.circle.center_m[0] + 1.3).abs() < 0.06 && out.circle.center_m[1].abs() < 0.06);
//! assert!((out.circle.radius_m - 2.0).abs() < 0.06);
//! assert!(out.command.vy_mps < 0.0);
//! ```

use crate::control::{
    ControlConfig, ControlConfigError, ControlError, Controller, VelocityCommand,
};
use crate::fusion::{Fusion, FusionError, FusionReport};
use crate::points::PointCloud;
use crate::polylabel::{DEFAULT_PRECISION_M, InscribedCircle, Polylabel, PolylabelError};
use crate::raster::{IMAGE_LEN, Image, raster};
use crate::rdp::{DEFAULT_EPSILON_M, Rdp, RdpError, RdpReport};
use crate::section::{
    SectionConfig, SectionError, SectionExtractor, SectionPolygon, SectionReport,
};
use thiserror::Error;
use tunnel_ipc::ScanSample;

/// Configuration of every step of the chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainConfig {
    /// Section tuning.
    pub section: SectionConfig,
    /// RDP tolerance ε, m.
    pub epsilon_m: f32,
    /// Polylabel precision, m.
    pub precision_m: f32,
    /// Controller gains and limits.
    pub control: ControlConfig,
}

impl Default for ChainConfig {
    fn default() -> Self {
        Self {
            section: SectionConfig::default(),
            epsilon_m: DEFAULT_EPSILON_M,
            precision_m: DEFAULT_PRECISION_M,
            control: ControlConfig::default(),
        }
    }
}

/// Which step failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum ChainError {
    /// Fusion rejected the attitude.
    #[error("fusion: {0}")]
    Fusion(#[from] FusionError),
    /// Section had too little evidence or a bad ψd.
    #[error("section: {0}")]
    Section(#[from] SectionError),
    /// Simplification rejected the section.
    #[error("simplify: {0}")]
    Rdp(#[from] RdpError),
    /// No safe circle could be found.
    #[error("polylabel: {0}")]
    Polylabel(#[from] PolylabelError),
    /// The controller rejected its input.
    #[error("control: {0}")]
    Control(#[from] ControlError),
}

/// Everything one frame of the chain produced (the buffers stay in the chain).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainOutput {
    /// Fusion counts.
    pub fusion: FusionReport,
    /// Points drawn into the image.
    pub drawn_points: usize,
    /// Section counts and gaps.
    pub section: SectionReport,
    /// Vertex counts before/after RDP.
    pub rdp: RdpReport,
    /// Circle C.
    pub circle: InscribedCircle,
    /// The command.
    pub command: VelocityCommand,
}

/// All task states and buffers, preallocated (about 150 kB: box it).
pub struct Chain {
    config: ChainConfig,
    fusion: Fusion,
    cloud: PointCloud,
    image: Image,
    section: SectionExtractor,
    section_polygon: SectionPolygon,
    rdp: Rdp,
    simplified: SectionPolygon,
    polylabel: Polylabel,
    controller: Controller,
}

impl Chain {
    /// Builds every task; `scan` gives the LiDAR geometry.
    pub fn new(scan: &ScanSample, config: ChainConfig) -> Result<Self, ControlConfigError> {
        Ok(Self {
            config,
            fusion: Fusion::new(scan),
            cloud: PointCloud::new(),
            image: [0.0; IMAGE_LEN],
            section: SectionExtractor::new(config.section),
            section_polygon: SectionPolygon::new(),
            rdp: Rdp::new(),
            simplified: SectionPolygon::new(),
            polylabel: Polylabel::new(),
            controller: Controller::new(config.control)?,
        })
    }

    /// One frame with attitude (roll, pitch, rad), heading error ψd (rad)
    /// and the time since the previous frame (s).
    pub fn step(
        &mut self,
        scan: &ScanSample,
        roll_rad: f32,
        pitch_rad: f32,
        psi_d_rad: f32,
        dt_s: f32,
    ) -> Result<ChainOutput, ChainError> {
        let fusion = self
            .fusion
            .step(scan, roll_rad, pitch_rad, &mut self.cloud)?;
        let drawn_points = raster(self.cloud.points(), roll_rad, pitch_rad, &mut self.image);
        let section =
            self.section
                .step(self.cloud.points(), psi_d_rad, &mut self.section_polygon)?;
        let rdp = self.rdp.step(
            &self.section_polygon,
            self.config.epsilon_m,
            &mut self.simplified,
        )?;
        let circle = self
            .polylabel
            .step(&self.simplified, self.config.precision_m)?;
        let command = self.controller.step(psi_d_rad, &circle, dt_s)?;
        Ok(ChainOutput {
            fusion,
            drawn_points,
            section,
            rdp,
            circle,
            command,
        })
    }

    /// The stabilized points of the last frame.
    pub fn cloud(&self) -> &PointCloud {
        &self.cloud
    }

    /// The network image of the last frame.
    pub fn image(&self) -> &Image {
        &self.image
    }

    /// The section polygon before simplification.
    pub fn section_polygon(&self) -> &[[f32; 2]] {
        &self.section_polygon
    }

    /// The simplified section given to polylabel.
    pub fn simplified(&self) -> &[[f32; 2]] {
        &self.simplified
    }

    /// The controller (to set the speed override or reset it after Hover).
    pub fn controller_mut(&mut self) -> &mut Controller {
        &mut self.controller
    }
}
