//! Labelled network inputs made in the simulator, as the paper made its
//! training set: the UAV placed at random in random tunnels, both LiDARs cast
//! with noise, the points fused and rastered by the very functions the
//! executive calls (`tunnel_tasks::fusion`, `tunnel_tasks::raster`), ψd as the
//! label.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::ops::RangeInclusive;
use tunnel_ipc::ScanSample;
use tunnel_sim::lidar::{LidarModel, LidarModelError, LidarPair, empty_scan_sample};
use tunnel_sim::tunnel::{
    GenerateError, Passage, SectionShape, Shape, TunnelSpec, generate, left_unit,
};
use tunnel_sim::world::{World, WorldError};
use tunnel_tasks::PointCloud;
use tunnel_tasks::fusion::{Fusion, FusionError};

use crate::dataset::SampleMeta;
use tunnel_tasks::raster::{IMAGE_LEN, Image, mean_wall_distance_m, raster_scaled, shrink_factor};

/// Errors of making samples: the simulator's and the fusion's, as they come.
#[derive(Debug, thiserror::Error)]
pub enum YawSamplesError {
    /// The LiDAR configuration is refused.
    #[error(transparent)]
    Lidar(#[from] LidarModelError),
    /// The tunnel cannot be generated.
    #[error(transparent)]
    Generate(#[from] GenerateError),
    /// The tunnel cannot be made a world to cast into.
    #[error(transparent)]
    World(#[from] WorldError),
    /// The scans cannot be fused.
    #[error(transparent)]
    Fusion(#[from] FusionError),
    /// The network or a route of it cannot be made.
    #[error(transparent)]
    Network(#[from] tunnel_sim::network::NetworkError),
}

/// Largest |ψd| of a sample, rad (paper: 40°).
pub const MAX_PSI_RAD: f64 = 40.0 * core::f64::consts::PI / 180.0;
/// Largest |roll| and |pitch| of a sample, rad (paper: 20°).
pub const MAX_TILT_RAD: f64 = 20.0 * core::f64::consts::PI / 180.0;
/// Largest distance of a sample from the axis, m (paper: 2 m).
pub const MAX_OFFSET_M: f64 = 2.0;
/// Smallest distance from the UAV to a wall, m (the airframe's half span).
pub const MIN_CLEARANCE_M: f64 = 0.45;

/// The paper's training roughness range (peak wall displacement over radius).
pub const PAPER_ROUGHNESS: RangeInclusive<f64> = 0.0..=0.4;

/// A random training tunnel (paper: radius 1–5 m, roughness 0–0.4, circular
/// and horseshoe sections, straight, curved, S and random shapes), with its
/// roughness drawn uniformly from `roughness`.
pub fn random_tunnel_spec(
    rng: &mut impl Rng,
    seed: u64,
    roughness: &RangeInclusive<f64>,
) -> TunnelSpec {
    let shape = match rng.random_range(0..4) {
        0 => Shape::Straight,
        1 => Shape::Curve,
        2 => Shape::S,
        _ => Shape::Random,
    };
    let mut spec = TunnelSpec::new(shape);
    spec.radius_m = rng.random_range(1.0..5.0);
    // One draw whatever the range, so the rest of the tunnel is the same.
    let (lo, hi) = (*roughness.start(), *roughness.end());
    spec.roughness = if lo < hi {
        rng.random_range(lo..hi)
    } else {
        let _: f64 = rng.random_range(0.0..1.0);
        lo
    };
    spec.seed = seed;
    spec.length_m = 60.0;
    spec.turn_deg = rng.random_range(30.0..120.0);
    spec.axis_step_m = 0.2;
    spec.ring_step_m = (spec.radius_m / 8.0).clamp(0.15, 0.4);
    spec.segments = 48;
    if rng.random_bool(0.5) {
        spec.section = SectionShape::Horseshoe {
            floor_depth_m: spec.radius_m * rng.random_range(0.5..0.85),
        };
    }
    spec
}

/// One labelled sample.
pub struct YawSample {
    /// Ground truth.
    pub meta: SampleMeta,
    /// The network input (CHW).
    pub image: Box<Image>,
    /// The scan's tunnel radius as the executive measures it (the mean
    /// distance of the points from the body's x axis,
    /// [`tunnel_tasks::raster::mean_wall_distance_m`]), m.
    pub wall_distance_m: f32,
}

/// Takes the executive's view from a pose: casts both LiDARs, fuses with the
/// given roll and pitch, and rasters the image. The training set's tunnels
/// (radius 1–5 m) are drawn unshrunk; [`Imager::with_shrink_above`] draws as
/// the executive does (a tunnel wider than its `[envelope]
/// cnn_shrink_above_m`, by default
/// [`tunnel_tasks::raster::CNN_SHRINK_ABOVE_M`], shrunk to it).
/// Buffers are reused.
pub struct Imager {
    shrink_above_m: f32,
    lidars: LidarPair,
    scan: Box<ScanSample>,
    fusion: Option<Fusion>,
    cloud: Box<PointCloud>,
    wall_distance_m: f32,
}

impl Imager {
    /// The paper's LiDAR pair with its default noise and 1 % dropouts.
    pub fn new() -> Result<Self, YawSamplesError> {
        let mut top = LidarModel::default_top();
        let mut bottom = LidarModel::default_bottom();
        for c in [&mut top, &mut bottom] {
            c.dropout_probability = 0.01;
        }
        Ok(Self {
            shrink_above_m: f32::INFINITY,
            lidars: LidarPair::new(top, bottom)?,
            scan: Box::new(empty_scan_sample()),
            fusion: None,
            cloud: Box::new(PointCloud::new()),
            wall_distance_m: f32::NAN,
        })
    }

    /// Draws tunnels wider than `shrink_above_m` shrunk to it, as an
    /// executive with `[envelope] cnn_shrink_above_m = shrink_above_m` does.
    pub fn with_shrink_above(mut self, shrink_above_m: f32) -> Self {
        self.shrink_above_m = shrink_above_m;
        self
    }

    /// The last view's tunnel radius as the executive measures it (the mean
    /// distance of its points from the body's x axis), m; NaN before a view.
    pub fn wall_distance_m(&self) -> f32 {
        self.wall_distance_m
    }

    /// Casts from `pose` and fuses with (`roll_rad`, `pitch_rad`) into the
    /// cloud; rasters into `image`.
    pub fn view(
        &mut self,
        world: &World,
        pose: &Isometry3<f64>,
        roll_rad: f32,
        pitch_rad: f32,
        rng: &mut impl Rng,
        image: &mut Image,
    ) -> Result<&PointCloud, YawSamplesError> {
        self.lidars.cast(world, pose, 0, 0, rng, &mut self.scan);
        let f = self.fusion.get_or_insert_with(|| Fusion::new(&self.scan));
        f.step(&self.scan, roll_rad, pitch_rad, &mut self.cloud)?;
        let points = self.cloud.points();
        self.wall_distance_m = mean_wall_distance_m(points);
        let scale = shrink_factor(self.wall_distance_m, self.shrink_above_m);
        raster_scaled(points, scale, roll_rad, pitch_rad, image);
        Ok(&self.cloud)
    }
}

/// The pose with ψd, roll and pitch relative to the axis sample `a`, at
/// `lateral_m` left and `vertical_m` above it.
pub fn pose_in_tunnel(
    a: &tunnel_sim::tunnel::AxisSample,
    lateral_m: f64,
    vertical_m: f64,
    psi_d_rad: f64,
    roll_rad: f64,
    pitch_rad: f64,
) -> Isometry3<f64> {
    let left = left_unit(&a.tangent);
    let up = a.tangent.cross(&left).normalize();
    let p = a.position + left * lateral_m + up * vertical_m;
    let heading = a.tangent.y.atan2(a.tangent.x);
    Isometry3::from_parts(
        Translation3::from(p.coords),
        UnitQuaternion::from_euler_angles(roll_rad, pitch_rad, heading + psi_d_rad),
    )
}

/// What ψd is measured against.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum YawLabel {
    /// The generator's smooth axis (the paper's label).
    #[default]
    Axis,
    /// The passage as built: the wall's ring centroids over 4 m around the UAV
    /// (`PASSAGE_WINDOW_M`; differs from the axis only on rough tunnels; `tunnel eval-yaw
    /// --label passage`).
    Passage,
}

/// Length of passage over which [`YawLabel::Passage`] takes the tunnel's direction, m: of
/// 1–8 m, the one the shipped CNN follows most closely on rough-triple-s (2 m: 3.97°,
/// 3 m: 3.63°, 4 m: 3.61°, 6 m: 4.08° RMSE).
pub const PASSAGE_WINDOW_M: f64 = 4.0;

/// Places the UAV `count` times in the tunnel of `spec` and makes the images,
/// labelled against `label`. Deterministic for a given `seed`.
pub fn tunnel_samples(
    spec: &TunnelSpec,
    count: usize,
    seed: u64,
    label: YawLabel,
) -> Result<Vec<YawSample>, YawSamplesError> {
    let tunnel = generate(spec)?;
    let passage = (label == YawLabel::Passage).then(|| Passage::new(&tunnel, spec.segments));
    let world = World::from_tunnel(&tunnel)?;
    let axis = &tunnel.axis;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut imager = Imager::new()?;
    let mut out = Vec::with_capacity(count);
    let margin = 6.0_f64.min(axis.length_m() / 4.0);
    let mut attempts = 0usize;
    while out.len() < count && attempts < 20 * count + 100 {
        attempts += 1;
        let s = rng.random_range(margin..axis.length_m() - margin);
        let a = axis.at(s);
        let drawn = RandomPose::draw(&mut rng, &a, a.radius_m.unwrap_or(spec.radius_m));
        if world.clearance(&Point3::from(drawn.pose.translation.vector)) < MIN_CLEARANCE_M {
            continue;
        }
        let label = passage.as_ref().map_or(drawn.psi_d_rad, |p| {
            p.psi_d_rad(drawn.psi_d_rad, s, PASSAGE_WINDOW_M)
        });
        out.push(drawn.sample(&mut imager, &world, label, &mut rng)?);
    }
    Ok(out)
}

/// A pose drawn as the paper drew its training poses: within [`MAX_OFFSET_M`] (at most 0.6
/// of the radius) of an axis sample, ψd within ±[`MAX_PSI_RAD`], roll and pitch within
/// ±[`MAX_TILT_RAD`].
pub struct RandomPose {
    /// The pose.
    pub pose: Isometry3<f64>,
    /// Its ψd against the axis sample, rad.
    pub psi_d_rad: f64,
    /// Its roll, rad.
    pub roll_rad: f64,
    /// Its pitch, rad.
    pub pitch_rad: f64,
}

impl RandomPose {
    /// Draws a pose about the axis sample `a` of a tunnel of radius `radius_m`.
    pub fn draw(rng: &mut impl Rng, a: &tunnel_sim::tunnel::AxisSample, radius_m: f64) -> Self {
        let max_off = MAX_OFFSET_M.min(0.6 * radius_m);
        let (rho, phi) = (
            max_off * rng.random::<f64>().sqrt(),
            rng.random_range(0.0..core::f64::consts::TAU),
        );
        let psi = rng.random_range(-MAX_PSI_RAD..MAX_PSI_RAD);
        let roll = rng.random_range(-MAX_TILT_RAD..MAX_TILT_RAD);
        let pitch = rng.random_range(-MAX_TILT_RAD..MAX_TILT_RAD);
        Self {
            pose: pose_in_tunnel(a, rho * phi.cos(), rho * phi.sin(), psi, roll, pitch),
            psi_d_rad: psi,
            roll_rad: roll,
            pitch_rad: pitch,
        }
    }

    /// The sample the executive's view from the pose makes, labelled `psi_d_rad`. The
    /// executive stabilizes with its attitude estimate, not the truth: the view is fused
    /// with slightly wrong roll and pitch (σ = 0.5°).
    pub fn sample(
        &self,
        imager: &mut Imager,
        world: &World,
        psi_d_rad: f64,
        rng: &mut impl Rng,
    ) -> Result<YawSample, YawSamplesError> {
        let err = 0.5f64.to_radians();
        let (r_est, p_est) = (
            (self.roll_rad + err * gauss(rng)) as f32,
            (self.pitch_rad + err * gauss(rng)) as f32,
        );
        let mut image: Box<Image> = Box::new([0.0; IMAGE_LEN]);
        imager.view(world, &self.pose, r_est, p_est, rng, &mut image)?;
        Ok(YawSample {
            meta: SampleMeta {
                psi_d_rad: psi_d_rad as f32,
                roll_rad: r_est,
                pitch_rad: p_est,
            },
            image,
            wall_distance_m: imager.wall_distance_m(),
        })
    }
}

fn gauss(rng: &mut impl Rng) -> f64 {
    // Box–Muller: enough for a training perturbation.
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (core::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::{PAPER_ROUGHNESS, YawLabel, random_tunnel_spec, tunnel_samples};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use tunnel_sim::tunnel::{Shape, TunnelSpec};

    /// Largest and RMS label difference (degrees) between the two labels of the same poses.
    fn label_gap_deg(roughness: f64) -> (f64, f64) {
        let mut spec = TunnelSpec::new(Shape::S);
        spec.length_m = 60.0;
        spec.roughness = roughness;
        spec.seed = 9;
        let axis = tunnel_samples(&spec, 40, 5, YawLabel::Axis).expect("axis samples");
        let passage = tunnel_samples(&spec, 40, 5, YawLabel::Passage).expect("passage samples");
        assert_eq!(axis.len(), passage.len());
        let mut max: f64 = 0.0;
        let mut sq = 0.0;
        for (a, p) in axis.iter().zip(&passage) {
            assert_eq!(a.image[..], p.image[..], "same poses, same images");
            assert_eq!(
                (a.meta.roll_rad, a.meta.pitch_rad),
                (p.meta.roll_rad, p.meta.pitch_rad)
            );
            let d = f64::from(p.meta.psi_d_rad - a.meta.psi_d_rad).to_degrees();
            max = max.max(d.abs());
            sq += d * d;
        }
        (max, (sq / axis.len() as f64).sqrt())
    }

    #[test]
    fn passage_labels_differ_from_axis_labels_only_on_rough_tunnels() {
        let (smooth_max, _) = label_gap_deg(0.0);
        assert!(smooth_max < 0.05, "smooth: {smooth_max}°");
        let (_, rough_rms) = label_gap_deg(0.4);
        assert!(rough_rms > 0.5, "rough: {rough_rms}°");
    }

    #[test]
    fn each_sample_carries_its_scans_radius() {
        // Tunnels of 1.5 and 4 m: the scan's radius is near the tunnel's,
        // and differs between poses (offsets, tilt).
        for radius_m in [1.5f64, 4.0] {
            let mut spec = TunnelSpec::new(Shape::Straight);
            spec.length_m = 40.0;
            spec.radius_m = radius_m;
            let samples = tunnel_samples(&spec, 20, 3, YawLabel::Axis).expect("samples");
            let r: Vec<f64> = samples
                .iter()
                .map(|s| f64::from(s.wall_distance_m))
                .collect();
            assert!(
                r.iter().all(|d| (d / radius_m - 1.0).abs() < 0.3),
                "{radius_m} m: {r:?}"
            );
            assert!(r.iter().any(|d| *d != r[0]), "{r:?}");
        }
    }

    #[test]
    fn roughness_range_changes_only_the_roughness() {
        for seed in 0..50u64 {
            let paper =
                random_tunnel_spec(&mut ChaCha8Rng::seed_from_u64(seed), seed, &PAPER_ROUGHNESS);
            assert!(
                PAPER_ROUGHNESS.contains(&paper.roughness),
                "{}",
                paper.roughness
            );
            let rough =
                random_tunnel_spec(&mut ChaCha8Rng::seed_from_u64(seed), seed, &(0.3..=0.4));
            assert!(
                (0.3..=0.4).contains(&rough.roughness),
                "{}",
                rough.roughness
            );
            let fixed =
                random_tunnel_spec(&mut ChaCha8Rng::seed_from_u64(seed), seed, &(0.25..=0.25));
            assert_eq!(fixed.roughness, 0.25);
            for s in [&rough, &fixed] {
                assert_eq!(s.shape, paper.shape);
                assert_eq!(s.radius_m, paper.radius_m);
                assert_eq!(s.turn_deg, paper.turn_deg);
                assert_eq!(s.section, paper.section);
            }
        }
    }
}
