//! LiDAR scans in a straight circular tunnel match the analytic ray–cylinder ranges.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tunnel_sim::lidar::{LidarModel, LidarPair, empty_scan_sample};
use tunnel_sim::tunnel::{Shape, TunnelSpec, generate};
use tunnel_sim::world::World;

const R: f64 = 2.0;

fn straight_world(segments: usize) -> World {
    let mut spec = TunnelSpec::new(Shape::Straight);
    spec.length_m = 80.0;
    spec.radius_m = R;
    spec.segments = segments;
    spec.ring_step_m = 1.0;
    World::from_tunnel(&generate(&spec).unwrap()).unwrap()
}

/// Range from `o` along unit `d` to the cylinder y² + z² = R² (the straight tunnel's wall).
fn analytic(o: &Point3<f64>, d: &Vector3<f64>) -> f64 {
    let a = d.y * d.y + d.z * d.z;
    let b = o.y * d.y + o.z * d.z;
    let c = o.y * o.y + o.z * o.z - R * R;
    (-b + (b * b - a * c).sqrt()) / a
}

fn random_pose(rng: &mut ChaCha8Rng) -> Isometry3<f64> {
    let t = Translation3::new(
        rng.random_range(20.0..60.0),
        rng.random_range(-0.8..0.8),
        rng.random_range(-0.8..0.8),
    );
    let q = UnitQuaternion::from_euler_angles(
        rng.random_range(-0.35..0.35),
        rng.random_range(-0.35..0.35),
        rng.random_range(-0.7..0.7),
    );
    Isometry3::from_parts(t, q)
}

/// Per-beam (measured − analytic) for both LiDARs over `n` random poses.
fn errors(lidars: &LidarPair, world: &World, n: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut scan = empty_scan_sample();
    let mut out = Vec::new();
    for k in 0..n {
        let pose = random_pose(&mut rng);
        lidars.cast(world, &pose, k as u64, k as u64, &mut rng, &mut scan);
        for (lidar, ls) in [(&lidars.top, &scan.top), (&lidars.bottom, &scan.bottom)] {
            let c = lidar.model();
            let o = pose * Point3::from(c.geometry.mount_offset_m);
            for (i, &r) in ls.ranges().iter().enumerate() {
                let d = pose.rotation * Vector3::from(c.geometry.beam_direction(i));
                let expect = analytic(&o, &d);
                assert!(
                    r.is_finite(),
                    "beam {i} of pose {k} has no return (expected {expect} m)"
                );
                out.push(f64::from(r) - expect);
            }
        }
    }
    out
}

#[test]
fn noiseless_ranges_match_the_cylinder() {
    let world = straight_world(96);
    let mut top = LidarModel::default_top();
    let mut bottom = LidarModel::default_bottom();
    top.range_noise_sigma_m = 0.0;
    bottom.range_noise_sigma_m = 0.0;
    let lidars = LidarPair::new(top, bottom).unwrap();
    let errs = errors(&lidars, &world, 20, 1);
    assert_eq!(errs.len(), 20 * 720);
    let worst = errs.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    // A 96-gon inscribed in the circle sits at most R(1 − cos(π/96)) ≈ 1.1 mm inside it,
    // more along oblique beams; the polygon is never outside the circle.
    assert!(worst < 0.006, "worst error {worst} m");
    assert!(
        errs.iter().all(|&e| e < 1e-4),
        "a range exceeds the circumscribed cylinder"
    );
}

#[test]
fn poses_placed_exactly_on_vertex_rings_get_every_return() {
    // Level, aligned poses on the axis at ring positions: the lateral beams lie in the
    // ring's plane, where a coplanar ring would put shared edges under every beam.
    let world = straight_world(48);
    let mut top = LidarModel::default_top();
    top.range_noise_sigma_m = 0.0;
    let mut bottom = LidarModel::default_bottom();
    bottom.range_noise_sigma_m = 0.0;
    let lidars = LidarPair::new(top, bottom).unwrap();
    let mut scan = empty_scan_sample();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for k in 10..70 {
        let pose = Isometry3::translation(k as f64, 0.0, 0.0);
        lidars.cast(&world, &pose, 0, 0, &mut rng, &mut scan);
        for (lidar, ls) in [(&lidars.top, &scan.top), (&lidars.bottom, &scan.bottom)] {
            let o = pose * Point3::from(lidar.model().geometry.mount_offset_m);
            for (i, &r) in ls.ranges().iter().enumerate() {
                let expect = analytic(&o, &Vector3::from(lidar.model().geometry.beam_direction(i)));
                assert!(
                    (f64::from(r) - expect).abs() < 0.02,
                    "x = {k}, beam {i}: {r} vs {expect}"
                );
            }
        }
    }
}

#[test]
fn noisy_ranges_have_the_configured_sigma() {
    let world = straight_world(96);
    let sigma = 0.02;
    let mut top = LidarModel::default_top();
    top.range_noise_sigma_m = sigma;
    let mut bottom = LidarModel::default_bottom();
    bottom.range_noise_sigma_m = sigma;
    let lidars = LidarPair::new(top, bottom).unwrap();
    let errs = errors(&lidars, &world, 20, 2);
    let n = errs.len() as f64;
    let mean = errs.iter().sum::<f64>() / n;
    let rms = (errs.iter().map(|e| (e - mean) * (e - mean)).sum::<f64>() / n).sqrt();
    assert!(mean.abs() < 0.003, "mean error {mean}");
    assert!(
        (rms - sigma).abs() < 0.1 * sigma,
        "rms {rms} vs sigma {sigma}"
    );
    assert!(errs.iter().all(|e| e.abs() < 6.0 * sigma));
}

#[test]
fn hokuyo_geometry_and_dropouts() {
    let world = straight_world(64);
    let mut top = LidarModel::hokuyo_ust10lx_top();
    top.dropout_probability = 0.2;
    let lidars = LidarPair::new(top, LidarModel::hokuyo_ust10lx_bottom()).unwrap();
    let mut scan = empty_scan_sample();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let pose = Isometry3::translation(40.0, 0.0, 0.0);
    lidars.cast(&world, &pose, 77, 5, &mut rng, &mut scan);
    assert_eq!((scan.seq, scan.stamp_ns, scan.top.stamp_ns), (5, 77, 77));
    assert_eq!(scan.top.ranges().len(), 1081);
    assert_eq!(scan.top.geometry.angle_increment_rad, 0.25f64.to_radians());
    assert_eq!(scan.bottom.geometry.tilt_rad, -45f64.to_radians());
    let dropped = scan.top.ranges().iter().filter(|r| r.is_nan()).count() as f64 / 1081.0;
    assert!(
        (0.15..0.25).contains(&dropped),
        "dropout fraction {dropped}"
    );
    assert!(
        scan.bottom
            .ranges()
            .iter()
            .all(|r| scan.bottom.is_return(*r))
    );
}

#[test]
fn beyond_max_range_is_no_return() {
    let world = straight_world(48);
    let mut top = LidarModel::default_top();
    top.geometry.range_max_m = 1.0;
    let lidars = LidarPair::new(top, LidarModel::default_bottom()).unwrap();
    let mut scan = empty_scan_sample();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    lidars.cast(
        &world,
        &Isometry3::translation(40.0, 0.0, 0.0),
        0,
        0,
        &mut rng,
        &mut scan,
    );
    assert!(
        scan.top
            .ranges()
            .iter()
            .all(|r| r.is_nan() && !scan.top.is_return(*r))
    );
    assert!(scan.bottom.ranges().iter().all(|r| r.is_finite()));
}

#[test]
fn invalid_configs_are_rejected() {
    let mut c = LidarModel::default_top();
    c.geometry.beam_count = 5000;
    assert!(LidarPair::new(c, LidarModel::default_bottom()).is_err());
    let mut c = LidarModel::default_top();
    c.geometry.range_min_m = 40.0;
    assert!(c.validate().is_err());
    let mut c = LidarModel::default_top();
    c.dropout_probability = 1.5;
    assert!(c.validate().is_err());
    let mut c = LidarModel::default_top();
    c.geometry.tilt_rad = f64::NAN;
    assert!(c.validate().is_err());
}

#[test]
fn beam_geometry_follows_design() {
    let c = LidarModel::default_top();
    let d0 = c.geometry.beam_direction(180); // β = 0
    let s = 0.5f64.sqrt();
    assert!((d0[0] - s).abs() < 1e-12 && d0[1].abs() < 1e-12 && (d0[2] - s).abs() < 1e-12);
    let d90 = c.geometry.beam_direction(270); // β = +90°: body +y
    assert!((d90[1] - 1.0).abs() < 1e-12);
    assert!((c.geometry.beam_angle_rad(0) + std::f64::consts::PI).abs() < 1e-12);
}
